#pragma once
// Helpers for the run store suites: a temporary directory per test, a raw SQLite connection to
// look at a store from outside demcal, and small run specs.
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "demcal/db/records.hpp"

#include "temp_dir.hpp"

namespace demcal::testing {

/// A plain SQLite connection, independent of demcal's Store.
class RawDb {
public:
  explicit RawDb(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
        SQLITE_OK)
      throw std::runtime_error("raw open failed: " + path);
    sqlite3_busy_timeout(db_, 10000);
  }
  ~RawDb() { sqlite3_close_v2(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;

  void exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      std::string msg = err ? err : "?";
      sqlite3_free(err);
      throw std::runtime_error("raw exec failed: " + sql + ": " + msg);
    }
  }
  /// First column of the first row as an integer (0 when there is no row).
  long long integer(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK)
      throw std::runtime_error("raw prepare failed: " + sql + ": " + sqlite3_errmsg(db_));
    long long v = 0;
    const int rc = sqlite3_step(s);
    if (rc == SQLITE_ROW) v = sqlite3_column_int64(s, 0);
    sqlite3_finalize(s);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) throw std::runtime_error("raw step failed: " + sql);
    return v;
  }
  std::string text(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK)
      throw std::runtime_error("raw prepare failed: " + sql + ": " + sqlite3_errmsg(db_));
    std::string v;
    if (sqlite3_step(s) == SQLITE_ROW && sqlite3_column_text(s, 0))
      v = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    sqlite3_finalize(s);
    return v;
  }

private:
  sqlite3* db_ = nullptr;
};

/// A run spec of the angle-of-repose kind; `k` varies the calibrated parameter.
inline db::RunSpec spec_for(double friction, std::int64_t seed = 1,
                            const std::string& material = "lactose") {
  db::RunSpec s;
  s.parameters = {{"friction", friction}, {"rolling_friction", 0.1}};
  s.experiment = {{"geometry", {{"drum_radius", 0.05}}},
                  {"particles", 2000},
                  {"material", {{"name", material}, {"density", 1540.0}}}};
  s.experiment_kind = "angle_of_repose";
  s.material = material;
  s.fidelity = "coarse";
  s.seed = seed;
  return s;
}

inline db::CampaignSpec campaign_spec(const std::string& name) {
  db::CampaignSpec c;
  c.name = name;
  c.design = "lhs";
  c.factors = {{"friction", {{"lo", 0.1}, {"hi", 0.9}}}};
  c.fidelity = "coarse";
  c.seeds = {1, 2};
  c.config = {{"experiment", "angle_of_repose"}, {"points", 8}};
  return c;
}

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f << bytes;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

} // namespace demcal::testing
