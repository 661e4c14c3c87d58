#pragma once
// What every fuzz target accepts of the reader it drives: the input loads, or it is refused with
// demcal::InputError, the error every reader documents for bad input (a message naming the file,
// the JSON path or line, and the allowed range). Anything else is a finding: an exception of
// another type escapes the target and reaches std::terminate (libFuzzer saves the input as a
// crash), and so do the sanitizers' reports, a run over -timeout (a hang) and a leak.
//
// The readers take file names, so each input is handed over as a file: an in-memory file
// (memfd) named by its /proc/self/fd path, rewritten for each input, which costs no disk I/O
// and leaves nothing behind.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "demcal/util/error.hpp"

namespace demcal::fuzz {

/// An in-memory file holding the current input. `suffix` ends its path, for readers that look at
/// the extension; the path is resolved by the kernel through the /proc/self/fd link.
class InputFile {
public:
  explicit InputFile(const char* name) : fd_(::memfd_create(name, 0)) {
    if (fd_ < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~InputFile() { ::close(fd_); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /// Replaces the file's content with the input; returns its path.
  const std::string& write(const std::uint8_t* data, std::size_t size) {
    if (::ftruncate(fd_, 0) != 0 ||
        (size > 0 && ::pwrite(fd_, data, size, 0) != static_cast<ssize_t>(size))) {
      std::perror("writing the input file");
      std::abort();
    }
    return path_;
  }

private:
  int fd_;
  std::string path_;
};

/// Runs `read`; a demcal::InputError is an accepted outcome, anything else propagates.
template <class F> void accepting_input_errors(F&& read) {
  try {
    read();
  } catch (const demcal::InputError&) {
    // The documented refusal of bad input.
  }
}

} // namespace demcal::fuzz
