#pragma once
// Plain aligned tables for the store commands (runs, campaigns).
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace demcal::cli {

using Row = std::vector<std::string>;

/// Columns padded to their widest cell; the last column is not padded (it may be long).
inline void print_table(const Row& header, const std::vector<Row>& rows) {
  std::vector<std::size_t> width(header.size(), 0);
  auto measure = [&](const Row& r) {
    for (std::size_t i = 0; i < r.size() && i < width.size(); ++i)
      width[i] = std::max(width[i], r[i].size());
  };
  measure(header);
  for (const auto& r : rows)
    measure(r);
  auto print = [&](const Row& r) {
    std::string line;
    for (std::size_t i = 0; i < r.size(); ++i) {
      line += r[i];
      if (i + 1 < r.size() && i < width.size())
        line += std::string(width[i] - r[i].size() + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ')
      line.pop_back();
    std::printf("%s\n", line.c_str());
  };
  print(header);
  for (const auto& r : rows)
    print(r);
}

} // namespace demcal::cli
