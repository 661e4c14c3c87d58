#pragma once
// The byte layout of the messages between rank 0 and the worker ranks (internal to cluster/).
// Doubles and integers travel as their bytes (memcpy), never as text: a result received is the
// result computed, bit for bit. All ranks run the same binary, so byte order and sizes agree.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "demcal/util/error.hpp"

namespace demcal::cluster::wire {

class Writer {
public:
  template <class T> void put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put(const std::string& s) {
    put(static_cast<std::uint64_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  const std::vector<unsigned char>& bytes() const { return bytes_; }

private:
  std::vector<unsigned char> bytes_;
};

class Reader {
public:
  explicit Reader(const std::vector<unsigned char>& bytes) : bytes_(bytes) {}
  template <class T> T get() {
    static_assert(std::is_arithmetic_v<T>);
    need(sizeof(T));
    T v;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string get_string() {
    const auto n = static_cast<std::size_t>(get<std::uint64_t>());
    need(n);
    std::string s(reinterpret_cast<const char*>(bytes_.data() + at_), n);
    at_ += n;
    return s;
  }
  /// A message with bytes left over was not the message the reader expected.
  void finish() const {
    DEMCAL_ASSERT(at_ == bytes_.size(), "an MPI message longer than its layout");
  }

private:
  void need(std::size_t n) const {
    DEMCAL_ASSERT(bytes_.size() - at_ >= n, "an MPI message shorter than its layout");
  }
  const std::vector<unsigned char>& bytes_;
  std::size_t at_ = 0;
};

} // namespace demcal::cluster::wire
