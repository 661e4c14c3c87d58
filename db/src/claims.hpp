#pragma once
// Which runs and campaigns a live connection is working on, private to demcal_db.
//
// A `running` row cannot tell a process that is computing it from one that was killed: both
// leave the row as it is. So each read-write connection also holds an open-file-description lock
// (Linux F_OFD_SETLK) on one byte per run it computes and per campaign it runs, in a file beside
// the store, `<store>-lock`. The kernel drops these locks when the connection closes or its
// process dies in any way (SIGKILL, out of memory), so a free byte means "nobody alive is on it".
// Open-file-description locks, unlike classic POSIX record locks, belong to one open() and not to
// the whole process: two connections of one process see each other's locks, and closing one
// connection never drops the locks of another.
//
// Every change of a run's lock happens inside the SQLite write transaction that changes its row,
// and every look at a lock (to declare a run abandoned) happens inside one too, so the row and
// its lock are always seen consistently. The file is never removed: a process that opened a new
// file under the same name while another still held locks on the old one would see no locks.
#include <cstdint>
#include <map>
#include <set>
#include <string>

namespace demcal::db::detail {

class ClaimLocks {
public:
  /// Opens (creates) `<store_path>-lock`; InputError naming it when that fails.
  explicit ClaimLocks(const std::string& store_path);
  ~ClaimLocks();
  ClaimLocks(const ClaimLocks&) = delete;
  ClaimLocks& operator=(const ClaimLocks&) = delete;

  /// Takes the lock of a run (a campaign); false when another connection holds it.
  bool lock_run(std::int64_t run) { return lock(2 * run); }
  bool lock_campaign(std::int64_t campaign) { return lock(2 * campaign + 1); }
  /// Drops it (nothing happens when this connection does not hold it).
  void unlock_run(std::int64_t run) { unlock(2 * run); }
  void unlock_campaign(std::int64_t campaign) { unlock(2 * campaign + 1); }
  /// Whether another connection, of this process or another, holds the lock of a run.
  bool run_held_elsewhere(std::int64_t run) const { return held_elsewhere(2 * run); }

  const std::string& path() const { return path_; }

private:
  bool lock(std::int64_t byte);
  void unlock(std::int64_t byte);
  bool held_elsewhere(std::int64_t byte) const;

  std::string path_;
  int fd_ = -1;
};

/// The runs that the connections of this process have claimed and not yet ended, by store path:
/// what a SIGINT handler marks interrupted before the process exits (store.hpp,
/// interrupt_claimed_runs). A claim is registered before its transaction commits; false when the
/// process is stopping (stop_claims() was called), and then the claim must not commit.
bool register_claim(const std::string& store_path, std::int64_t run);
void unregister_claim(const std::string& store_path, std::int64_t run);
/// From now on register_claim() refuses; returns the registry as it stands: store path -> run
/// ids. Whatever claim committed before is in it, and no claim commits after.
std::map<std::string, std::set<std::int64_t>> stop_claims();
/// What a thread that must not claim any more does while the process exits: waits for ever.
[[noreturn]] void wait_for_exit();

} // namespace demcal::db::detail
