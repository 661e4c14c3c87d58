#pragma once
// Thin RAII layer over the SQLite C API, private to demcal_db. It owns the connection and its
// prepared statements and turns every failing result code into an exception that names the store
// file. No callback is ever registered with SQLite (the busy wait is sqlite3_busy_timeout's
// built-in handler), so no C++ exception can unwind through SQLite's C frames.
#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

namespace demcal::db::detail {

class Connection {
public:
  Connection(std::string path, bool read_only, std::chrono::milliseconds busy_timeout);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  bool read_only() const { return read_only_; }
  std::chrono::milliseconds busy_timeout() const { return busy_timeout_; }

  /// Throws the exception that fits result code `rc` (see sqlite.cpp); `what` says what was being
  /// done, e.g. "inserting a run".
  [[noreturn]] void fail(int rc, std::string_view what) const;
  /// Runs one or more statements that return no rows (schema scripts, PRAGMA assignments).
  void exec(const std::string& sql, std::string_view what);
  /// Rows changed by the last INSERT, UPDATE or DELETE.
  std::int64_t changes() const { return sqlite3_changes64(db_); }
  /// The cached prepared statement for `sql`, compiled on first use.
  sqlite3_stmt* statement(const char* sql);

private:
  /// For the message of an I/O error without its errno: the store's file system is full; this
  /// process runs under a file size limit (ulimit -f).
  bool no_space_left() const;
  static bool file_size_limited();
  /// Read-only connections: whether the file can only be read as immutable (sqlite.cpp).
  bool needs_immutable();
  void reopen_immutable();

  sqlite3* db_ = nullptr;
  std::string path_;
  bool read_only_;
  std::chrono::milliseconds busy_timeout_;
  std::unordered_map<std::string, sqlite3_stmt*> cache_;
};

/// One use of a cached statement: binds, steps, reads columns; resets the statement and clears
/// its bindings when it goes out of scope, so that no statement keeps a read snapshot open (an
/// open snapshot would stop WAL checkpoints and hide other connections' commits).
class Query {
public:
  Query(Connection& c, const char* sql, std::string_view what);
  ~Query();
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;

  // Parameters are numbered from 1, as in SQLite.
  Query& bind(int i, std::int64_t v);
  Query& bind(int i, double v);
  Query& bind(int i, std::string_view v);
  Query& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Query& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Query& bind_null(int i);
  template <class T> Query& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  /// Advances to the next row; false when there are no more.
  bool step();
  /// Runs a statement that returns no rows.
  void run();
  /// Rewinds the statement for another execution, keeping the bindings.
  void reset() { sqlite3_reset(s_); }

  bool is_null(int col) const;
  std::int64_t int64(int col) const;
  double real(int col) const;
  std::string text(int col) const; // "" for NULL
  std::optional<std::int64_t> opt_int64(int col) const;
  std::optional<double> opt_real(int col) const;

private:
  Connection& c_;
  sqlite3_stmt* s_;
  std::string_view what_;
};

/// A write transaction. BEGIN IMMEDIATE takes the write lock at the start, waiting through the
/// busy timeout: a deferred transaction would start as a reader and, in WAL mode, fail at once
/// with SQLITE_BUSY_SNAPSHOT (no waiting) when another connection committed in between.
/// Rolls back unless commit() was called.
class Transaction {
public:
  Transaction(Connection& c, std::string_view what);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();
  /// Ends the transaction now, writing nothing (what the destructor does otherwise).
  void rollback();

private:
  Connection& c_;
  std::string_view what_;
  bool open_ = true;
};

/// A read transaction: every query inside sees one snapshot of the store (in WAL mode, without
/// blocking the writer), so that a run and its responses are read consistently.
class Snapshot {
public:
  Snapshot(Connection& c, std::string_view what);
  ~Snapshot();
  Snapshot(const Snapshot&) = delete;
  Snapshot& operator=(const Snapshot&) = delete;

private:
  Connection& c_;
};

} // namespace demcal::db::detail
