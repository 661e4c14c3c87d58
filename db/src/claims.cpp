#include "claims.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "demcal/db/records.hpp"
#include "demcal/util/error.hpp"

namespace demcal::db::detail {

namespace {

struct flock byte_range(std::int64_t byte, short type) {
  struct flock fl {};
  fl.l_type = type;
  fl.l_whence = SEEK_SET;
  fl.l_start = static_cast<off_t>(byte);
  fl.l_len = 1;
  fl.l_pid = 0; // required to be 0 for open-file-description locks
  return fl;
}

std::string errno_text() {
  return std::strerror(errno);
}

} // namespace

ClaimLocks::ClaimLocks(const std::string& store_path) : path_(store_path + "-lock") {
  // O_CLOEXEC: a child started with exec (a test harness, a helper) must not inherit the open
  // file description, or it would keep this connection's locks alive after the process died.
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw InputError("cannot open store " + store_path + ": cannot open its lock file " + path_ +
                     ": " + errno_text());
}

ClaimLocks::~ClaimLocks() {
  // Closing the last descriptor of the open file description drops every lock it holds.
  if (fd_ >= 0) ::close(fd_);
}

bool ClaimLocks::lock(std::int64_t byte) {
  struct flock fl = byte_range(byte, F_WRLCK);
  if (::fcntl(fd_, F_OFD_SETLK, &fl) == 0) return true;
  if (errno == EAGAIN || errno == EACCES) return false;
  throw StoreError("lock file " + path_ + ": cannot take a lock: " + errno_text() +
                   " (the store needs a local file system)");
}

void ClaimLocks::unlock(std::int64_t byte) {
  struct flock fl = byte_range(byte, F_UNLCK);
  // Unlocking a range this description does not hold succeeds and changes nothing; it cannot
  // fail on a valid descriptor, and there is nothing a caller could do about it if it did.
  (void)::fcntl(fd_, F_OFD_SETLK, &fl);
}

bool ClaimLocks::held_elsewhere(std::int64_t byte) const {
  struct flock fl = byte_range(byte, F_WRLCK);
  if (::fcntl(fd_, F_OFD_GETLK, &fl) != 0)
    throw StoreError("lock file " + path_ + ": cannot read a lock: " + errno_text());
  // Locks of this same open file description never conflict, so they read as F_UNLCK.
  return fl.l_type != F_UNLCK;
}

namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, std::set<std::int64_t>> runs;
  bool stopping = false;
};

Registry& registry() {
  // Never destroyed: a signal-handling thread may read it while the process exits.
  static Registry* r = new Registry;
  return *r;
}

} // namespace

bool register_claim(const std::string& store_path, std::int64_t run) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  if (r.stopping) return false;
  r.runs[store_path].insert(run);
  return true;
}

void unregister_claim(const std::string& store_path, std::int64_t run) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto it = r.runs.find(store_path);
  if (it == r.runs.end()) return;
  it->second.erase(run);
  if (it->second.empty()) r.runs.erase(it);
}

std::map<std::string, std::set<std::int64_t>> stop_claims() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.stopping = true;
  return r.runs;
}

void wait_for_exit() {
  for (;;)
    std::this_thread::sleep_for(std::chrono::hours(1));
}

} // namespace demcal::db::detail
