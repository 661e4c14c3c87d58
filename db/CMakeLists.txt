# demcal_db: the run store (SQLite). Depends on util only; SQLite is an implementation detail that
# never appears in the public headers, so it is linked PRIVATE.
find_package(SQLite3 3.38 REQUIRED)  # 3.38: JSON functions built in (json_valid in CHECK constraints)

add_library(demcal_db
  src/canonical_json.cpp
  src/claims.cpp
  src/clock.cpp
  src/records.cpp
  src/schema.cpp
  src/sha256.cpp
  src/sqlite.cpp
  src/store.cpp)
add_library(demcal::db ALIAS demcal_db)
set_target_properties(demcal_db PROPERTIES EXPORT_NAME db OUTPUT_NAME demcal_db)
target_include_directories(demcal_db PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(demcal_db
  PUBLIC demcal_util nlohmann_json::nlohmann_json
  PRIVATE demcal_warnings $<BUILD_INTERFACE:SQLite::SQLite3>)

# A static archive still needs libsqlite3 at the consumer's final link. The installed package
# config does not look up SQLite3, so exporting the imported target SQLite::SQLite3 would break
# find_package(demcal); the installed interface names the system library instead (-lsqlite3).
# A shared demcal_db resolves SQLite itself and exports nothing.
get_target_property(DEMCAL_DB_TYPE demcal_db TYPE)
if(DEMCAL_DB_TYPE STREQUAL "STATIC_LIBRARY")
  target_link_libraries(demcal_db INTERFACE $<INSTALL_INTERFACE:$<LINK_ONLY:sqlite3>>)
endif()

install(TARGETS demcal_db EXPORT demcalTargets)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
