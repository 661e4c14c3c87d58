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
#include <nlohmann/json.hpp>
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

/// Finding 1 (docs/reliability.md): JsonNode::load_file turns a JSON syntax error into an
/// InputError but lets nlohmann's out_of_range through, which a number too large for a double
/// ("1E400") raises while parsing; the CLI then reports an internal error (exit status 3). Every
/// JSON reader goes through load_file, so the fuzzer would find nothing else. Until the reader is
/// fixed, such inputs are set aside here (the finding's reproducer is kept in findings/), so
/// that the readers behind the parse are fuzzed too.
inline bool json_number_overflow(const std::uint8_t* data, std::size_t size) {
  try {
    (void)nlohmann::json::parse(data, data + size);
  } catch (const nlohmann::json::out_of_range&) {
    return true;
  } catch (const nlohmann::json::exception&) {
    // A syntax error: load_file reports it as an InputError, which is for the reader to do.
  }
  return false;
}

/// Finding 2 (docs/reliability.md): the CSV importers accept cells that are not UTF-8 (an export
/// in Windows-1252 with a "µ" or a "°"), and writing the imported document then fails inside
/// nlohmann::json (type_error 316, "invalid UTF-8 byte"); the CLI reports an internal error. Set
/// aside here, as finding 1 is, so that the importers are fuzzed past it.
template <class F> void setting_aside_invalid_utf8(F&& write) {
  try {
    write();
  } catch (const nlohmann::json::type_error& e) {
    if (e.id != 316) throw;
  }
}

/// Runs `read`; a demcal::InputError is an accepted outcome, anything else propagates.
template <class F> void accepting_input_errors(F&& read) {
  try {
    read();
  } catch (const demcal::InputError&) {
    // The documented refusal of bad input.
  }
}

} // namespace demcal::fuzz
