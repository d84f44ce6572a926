// Section 3's row rules over blocks of rows checked in parallel, for the
// detections reader and a raw source's matched rows.
#pragma once

#include <optional>
#include <vector>

#include "calib/detections.hpp"
#include "joined_parallel_for.hpp"

namespace calib::io::detail {

// The first violating row is the first of the first block that has one, as
// a check from the top would find. Threads joined before it returns.
inline std::optional<Violation> FirstRowViolation(const Detections& d) {
  constexpr Eigen::Index kBlock = 1 << 16;
  const Eigen::Index n = d.size();
  const auto blocks = static_cast<std::size_t>((n + kBlock - 1) / kBlock);
  std::vector<std::optional<Violation>> found(blocks);
  JoinedParallelFor(blocks, [&](std::size_t b) {
    const auto begin = static_cast<Eigen::Index>(b) * kBlock;
    found[b] = FindRowViolation(d, begin, std::min(n, begin + kBlock));
  });
  for (auto& v : found) {
    if (v) return std::move(v);
  }
  return std::nullopt;
}

}  // namespace calib::io::detail
