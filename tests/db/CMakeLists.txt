# The run store (db/). The suites open real SQLite files in temporary directories; a raw SQLite
# connection (linked directly) inspects and tampers with them the way another program would.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

demcal_add_test(test_db LABEL unit
  SOURCES test_hash.cpp test_store_open.cpp test_store_runs.cpp test_store_results.cpp
          test_store_concurrency.cpp
  LIBS demcal_db SQLite::SQLite3 Threads::Threads)

# The CLI commands `runs` and `campaigns`, run as a user would run them: the demcal executable in a
# child process, stdout and stderr captured separately, stores prepared through the library.
if(TARGET demcal)
  demcal_add_test(test_db_cli LABEL integration SOURCES test_cli.cpp LIBS demcal_db)
  target_compile_definitions(test_db_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>")
  add_dependencies(test_db_cli demcal)
endif()
