#include "sqlite.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "demcal/db/records.hpp"
#include "demcal/util/error.hpp"

namespace demcal::db::detail {

Connection::Connection(std::string path, bool read_only, std::chrono::milliseconds busy_timeout)
    : path_(std::move(path)), read_only_(read_only), busy_timeout_(busy_timeout) {
  std::error_code ec;
  // Checked before SQLite sees the path: SQLite would create a missing file (which a read-only
  // command must never do) and open a directory read-only without complaint.
  if (std::filesystem::is_directory(path_, ec))
    throw InputError("cannot open store " + path_ + ": it is a directory");
  if (read_only_ && !std::filesystem::exists(path_, ec))
    throw InputError("store " + path_ + " does not exist");

  const int flags =
      read_only_ ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  const int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    // Even a failed open may allocate a handle (to carry the message); it must be closed.
    const std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw InputError("cannot open store " + path_ + ": " + detail +
                     (read_only_ ? "" : " (does its directory exist, and is it writable?)"));
  }
  sqlite3_extended_result_codes(db_, 1);
  if (read_only_ && needs_immutable()) reopen_immutable();
  // A file that cannot be opened for writing is silently opened read-only by SQLite; every later
  // write would then fail far from the cause. Refuse it here instead.
  if (!read_only_ && sqlite3_db_readonly(db_, "main") == 1) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw InputError("store " + path_ + " is not writable");
  }
  // SQLite's built-in busy handler (no callback of ours, so no exception can cross C frames).
  const auto ms = std::clamp<std::chrono::milliseconds::rep>(busy_timeout_.count(), 0, INT_MAX);
  sqlite3_busy_timeout(db_, static_cast<int>(ms));
}

// A WAL store is read through its -shm file, which a reader creates when it is missing. On a
// read-only file system (a read-only mount, a snapshot) it cannot, and SQLite refuses to read at
// all ("unable to open database file"). Without -wal and -shm files no writer has the store open
// (a writer creates both), and nobody can become one on read-only media, so the file is immutable
// there and may be read as such.
bool Connection::needs_immutable() {
  std::error_code ec;
  if (std::filesystem::exists(path_ + "-wal", ec) || std::filesystem::exists(path_ + "-shm", ec))
    return false;
  const int rc = sqlite3_exec(db_, "SELECT count(*) FROM sqlite_master", nullptr, nullptr, nullptr);
  return (rc & 0xff) == SQLITE_CANTOPEN;
}

void Connection::reopen_immutable() {
  sqlite3_close_v2(db_);
  db_ = nullptr;
  // A URI filename: every byte but the unreserved ones percent-encoded, so that '?', '#' and '%'
  // in the path stay part of it.
  std::string uri = "file:";
  for (unsigned char ch : path_) {
    if (std::isalnum(ch) || ch == '/' || ch == '.' || ch == '-' || ch == '_' || ch == '~') {
      uri += static_cast<char>(ch);
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", ch);
      uri += hex;
    }
  }
  uri += "?immutable=1";
  const int rc =
      sqlite3_open_v2(uri.c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
  if (rc != SQLITE_OK) {
    const std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw InputError("cannot open store " + path_ + " on a read-only file system: " + detail);
  }
  sqlite3_extended_result_codes(db_, 1);
}

Connection::~Connection() {
  for (auto& [sql, stmt] : cache_)
    sqlite3_finalize(stmt);
  // close_v2 never fails for lack of finalisation; in WAL mode the last connection to close
  // checkpoints and removes the -wal and -shm files.
  sqlite3_close_v2(db_);
}

bool Connection::no_space_left() const {
  std::error_code ec;
  const auto space = std::filesystem::space(std::filesystem::absolute(path_, ec).parent_path(), ec);
  return !ec && space.available == 0;
}

bool Connection::file_size_limited() {
  struct rlimit limit {};
  return ::getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY;
}

void Connection::fail(int rc, std::string_view what) const {
  const std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
  const std::string during = std::string(what);
  switch (rc & 0xff) {
  case SQLITE_NOTADB:
  case SQLITE_CORRUPT:
    throw InputError("store " + path_ + " is corrupt or not an SQLite database (" + detail +
                     ", while " + during + ")");
  case SQLITE_CANTOPEN:
    throw InputError("cannot open store " + path_ + ": " + detail + " (while " + during + ")");
  case SQLITE_READONLY:
  case SQLITE_PERM:
  case SQLITE_AUTH:
    throw InputError("store " + path_ + " is not writable" +
                     (read_only_ ? " (opened read-only)" : "") + ": " + detail + " (while " +
                     during + ")");
  case SQLITE_FULL:
    throw InputError("cannot write store " + path_ + ": the disk or quota is full (while " +
                     during + ")");
  case SQLITE_IOERR: {
    // SQLite reports a failed write() as a full disk only when the write was short; the same
    // causes failing outright come as I/O errors. The errno behind them tells them apart when
    // SQLite kept it; when it did not, the limits of this process and the file system still do.
    const int e = db_ ? sqlite3_system_errno(db_) : 0;
    if (e == ENOSPC || e == EDQUOT || (e == 0 && no_space_left()))
      throw InputError("cannot write store " + path_ + ": the disk or quota is full (while " +
                       during + ")");
    if (e == EFBIG || (e == 0 && file_size_limited()))
      throw InputError("cannot write store " + path_ +
                       ": the file size limit of this process is reached (ulimit -f; while " +
                       during + ")");
    if (e == EROFS)
      throw InputError("store " + path_ + " is not writable: read-only file system (while " +
                       during + ")");
    throw StoreError("store " + path_ + ": " + during + " failed: " + detail +
                     (e ? std::string(" (") + std::strerror(e) + ")" : std::string()));
  }
  case SQLITE_BUSY:
  case SQLITE_LOCKED:
    // Usually after waiting the whole busy timeout; SQLite also refuses at once where waiting
    // could deadlock, which demcal avoids by taking write locks up front (BEGIN IMMEDIATE).
    throw StoreError("store " + path_ + " is locked by another connection (gave up after " +
                     "waiting up to " + std::to_string(busy_timeout_.count()) + " ms while " +
                     during + ")");
  default:
    throw StoreError("store " + path_ + ": " + during + " failed: " + detail);
  }
}

void Connection::exec(const std::string& sql, std::string_view what) {
  // No callback: exec is only used for statements that return no rows.
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) fail(rc, what);
}

sqlite3_stmt* Connection::statement(const char* sql) {
  auto it = cache_.find(sql);
  if (it != cache_.end()) return it->second;
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_finalize(stmt);
    fail(rc, std::string("preparing \"") + sql + "\"");
  }
  cache_.emplace(sql, stmt);
  return stmt;
}

Query::Query(Connection& c, const char* sql, std::string_view what)
    : c_(c), s_(c.statement(sql)), what_(what) {
  // A cached statement serves one Query at a time; nesting two uses of the same SQL would
  // silently restart the outer one.
  DEMCAL_ASSERT(sqlite3_stmt_busy(s_) == 0, std::string("statement in use: ") + sql);
}

Query::~Query() {
  sqlite3_reset(s_);
  sqlite3_clear_bindings(s_);
}

Query& Query::bind(int i, std::int64_t v) {
  const int rc = sqlite3_bind_int64(s_, i, v);
  if (rc != SQLITE_OK) c_.fail(rc, what_);
  return *this;
}

Query& Query::bind(int i, double v) {
  const int rc = sqlite3_bind_double(s_, i, v);
  if (rc != SQLITE_OK) c_.fail(rc, what_);
  return *this;
}

Query& Query::bind(int i, std::string_view v) {
  // A null data pointer would bind SQL NULL instead of the empty string.
  const char* data = v.data() ? v.data() : "";
  const int rc = sqlite3_bind_text64(s_, i, data, v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) c_.fail(rc, what_);
  return *this;
}

Query& Query::bind_null(int i) {
  const int rc = sqlite3_bind_null(s_, i);
  if (rc != SQLITE_OK) c_.fail(rc, what_);
  return *this;
}

bool Query::step() {
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  c_.fail(rc, what_);
}

void Query::run() {
  const bool row = step();
  DEMCAL_ASSERT(!row, std::string("statement returned a row: ") + sqlite3_sql(s_));
}

bool Query::is_null(int col) const {
  return sqlite3_column_type(s_, col) == SQLITE_NULL;
}
std::int64_t Query::int64(int col) const {
  return sqlite3_column_int64(s_, col);
}
double Query::real(int col) const {
  return sqlite3_column_double(s_, col);
}

std::string Query::text(int col) const {
  const auto* p = sqlite3_column_text(s_, col);
  if (!p) return {};
  return std::string(reinterpret_cast<const char*>(p),
                     static_cast<std::size_t>(sqlite3_column_bytes(s_, col)));
}

std::optional<std::int64_t> Query::opt_int64(int col) const {
  if (is_null(col)) return std::nullopt;
  return int64(col);
}

std::optional<double> Query::opt_real(int col) const {
  if (is_null(col)) return std::nullopt;
  return real(col);
}

Transaction::Transaction(Connection& c, std::string_view what) : c_(c), what_(what) {
  c_.exec("BEGIN IMMEDIATE", what_);
}

Transaction::~Transaction() {
  // SQLite may already have rolled back on its own after some errors (SQLITE_FULL, I/O errors);
  // rolling back again would fail, and a destructor must not throw anyway.
  if (open_ && sqlite3_get_autocommit(c_.handle()) == 0)
    sqlite3_exec(c_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  c_.exec("COMMIT", what_);
  open_ = false;
}

void Transaction::rollback() {
  if (open_ && sqlite3_get_autocommit(c_.handle()) == 0)
    sqlite3_exec(c_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  open_ = false;
}

Snapshot::Snapshot(Connection& c, std::string_view what) : c_(c) {
  c_.exec("BEGIN", what);
}

Snapshot::~Snapshot() {
  // Nothing was written, so ending the transaction either way is the same; ROLLBACK cannot fail
  // for want of a lock, COMMIT could.
  if (sqlite3_get_autocommit(c_.handle()) == 0)
    sqlite3_exec(c_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

} // namespace demcal::db::detail
