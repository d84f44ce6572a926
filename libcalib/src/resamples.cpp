#include "calib/resamples.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>

#include "calib/error.hpp"
#include "calib/rng.hpp"

namespace calib {

FrameIndex IndexFrames(const Int64Array& sample, const std::vector<Eigen::Index>& rows) {
  FrameIndex frames;
  frames.sample.reserve(rows.size());
  for (Eigen::Index row : rows) frames.sample.push_back(sample(row));
  std::sort(frames.sample.begin(), frames.sample.end());
  frames.sample.erase(std::unique(frames.sample.begin(), frames.sample.end()), frames.sample.end());
  if (frames.sample.size() > static_cast<size_t>(std::numeric_limits<std::int32_t>::max()))
    throw Error(ErrorCode::kInvalidData, "the rows hold more than 2^31 - 1 frames; the bootstrap takes fewer");
  frames.of_row.resize(rows.size());
  std::vector<std::int64_t> first(frames.sample.size() + 1, 0);
  for (size_t j = 0; j < rows.size(); ++j) {
    const auto at = std::lower_bound(frames.sample.begin(), frames.sample.end(), sample(rows[j]));
    frames.of_row[j] = static_cast<std::int32_t>(at - frames.sample.begin());
    ++first[static_cast<size_t>(frames.of_row[j]) + 1];
  }
  // A counting sort of the positions by frame (stable: positions ascend
  // within a frame).
  for (size_t f = 1; f < first.size(); ++f) first[f] += first[f - 1];
  frames.by_frame.resize(rows.size());
  for (size_t j = 0; j < rows.size(); ++j)
    frames.by_frame[static_cast<size_t>(first[static_cast<size_t>(frames.of_row[j])]++)] =
        static_cast<std::int64_t>(j);
  return frames;
}

Resamples::Resamples(std::int64_t num_frames, int replicates)
    : num_frames_(num_frames),
      replicates_(replicates),
      low_(std::make_unique_for_overwrite<std::uint8_t[]>(static_cast<size_t>(num_frames) *
                                                           static_cast<size_t>(replicates))) {}

template <typename DrawsOf>
void Resamples::StoreInBlocks(const DrawsOf& draws_of) {
  constexpr int kBlock = 64;
  const int blocks = (replicates_ + kBlock - 1) / kBlock;
  std::vector<std::vector<High>> high(static_cast<size_t>(blocks));
  std::vector<std::uint8_t> block_max(static_cast<size_t>(blocks), 0);
  tbb::parallel_for(0, blocks, [&](int block) {
    const int first = block * kBlock, count = std::min(kBlock, replicates_ - first);
    // The block's counts mod 256, frame-major as low_; a count passing 255
    // wraps to 0 and adds a multiple of 256 to `wraps`.
    std::vector<std::uint8_t> counts(static_cast<size_t>(num_frames_) * kBlock, 0);
    std::vector<High>& wraps = high[static_cast<size_t>(block)];
    for (int j = 0; j < count; ++j) {
      draws_of(first + j, [&](std::int64_t f) {
        if (++counts[static_cast<size_t>(f) * kBlock + static_cast<size_t>(j)] == 0) wraps.push_back({first + j, f, 1});
      });
    }
    block_max[static_cast<size_t>(block)] = counts.empty() ? 0 : *std::max_element(counts.begin(), counts.end());
    for (std::int64_t f = 0; f < num_frames_; ++f) {
      std::copy_n(counts.data() + static_cast<size_t>(f) * kBlock, count,
                  low_.get() + static_cast<size_t>(f) * static_cast<size_t>(replicates_) + static_cast<size_t>(first));
    }
  });
  for (std::uint8_t m : block_max) max_count_ = std::max<std::int64_t>(max_count_, m);
  for (auto& block : high) {
    std::sort(block.begin(), block.end(), [](const High& a, const High& b) {
      return a.replicate < b.replicate || (a.replicate == b.replicate && a.frame < b.frame);
    });
    for (const High& h : block) {
      if (!high_.empty() && high_.back().replicate == h.replicate && high_.back().frame == h.frame) {
        high_.back().multiple += h.multiple;
      } else {
        high_.push_back(h);
      }
    }
  }
  for (const High& h : high_) max_count_ = std::max(max_count_, 256 * h.multiple + 255);
}

Resamples Resamples::Draw(std::int64_t num_frames, int replicates, std::uint64_t seed) {
  // No frame (a part without rows) makes resamples of nothing, whose
  // figures are all undefined.
  if (num_frames < 0 || replicates < 1)
    throw Error(ErrorCode::kOther, "Resamples::Draw: needs a frame count >= 0 and at least one resample");
  Resamples out(num_frames, replicates);
  const auto n = static_cast<std::uint64_t>(num_frames);
  out.StoreInBlocks([&](int r, const auto& add) {
    Rng rng(seed, static_cast<std::uint64_t>(r));
    for (std::int64_t k = 0; k < num_frames; ++k) add(static_cast<std::int64_t>(rng.Below(n)));
  });
  return out;
}

Resamples Resamples::FromDraws(std::int64_t num_frames,
                               const std::vector<std::vector<std::int64_t>>& draws,
                               const std::string& what) {
  if (draws.empty() || draws.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    ThrowUsage(what + ": give at least one resample (and fewer than 2^31)");
  for (size_t r = 0; r < draws.size(); ++r) {
    if (static_cast<std::int64_t>(draws[r].size()) != num_frames) {
      ThrowUsage(what + ": resample " + std::to_string(r) + " draws " + std::to_string(draws[r].size()) +
                 " frames; each draws as many as there are frames, " + std::to_string(num_frames));
    }
    for (size_t k = 0; k < draws[r].size(); ++k) {
      if (draws[r][k] < 0 || draws[r][k] >= num_frames) {
        ThrowUsage(what + ": resample " + std::to_string(r) + ", entry " + std::to_string(k) + " is frame " +
                   std::to_string(draws[r][k]) + "; frames are numbered 0 to " +
                   std::to_string(num_frames - 1) + " in ascending order of `sample`");
      }
    }
  }
  Resamples out(num_frames, static_cast<int>(draws.size()));
  out.StoreInBlocks([&](int r, const auto& add) {
    for (std::int64_t f : draws[static_cast<size_t>(r)]) add(f);
  });
  return out;
}

std::int64_t Resamples::Count(int r, std::int64_t f) const {
  std::int64_t c = low_[static_cast<size_t>(f) * static_cast<size_t>(replicates_) + static_cast<size_t>(r)];
  for (const High& h : high_)
    if (h.replicate == r && h.frame == f) c += 256 * h.multiple;
  return c;
}

void Resamples::Weights(int first, int count, int lanes, double* out) const {
  WeightsAs(first, count, lanes, out);
}

void Resamples::Weights(int first, int count, int lanes, float* out) const {
  WeightsAs(first, count, lanes, out);
}

template <typename T>
void Resamples::WeightsAs(int first, int count, int lanes, T* out) const {
  for (std::int64_t f = 0; f < num_frames_; ++f) {
    const std::uint8_t* row =
        low_.get() + static_cast<size_t>(f) * static_cast<size_t>(replicates_) + static_cast<size_t>(first);
    T* w = out + static_cast<size_t>(f) * static_cast<size_t>(lanes);
    for (int j = 0; j < count; ++j) w[j] = row[j];
    for (int j = count; j < lanes; ++j) w[j] = 0;
  }
  const auto begin = std::lower_bound(high_.begin(), high_.end(), first,
                                      [](const High& h, int r) { return h.replicate < r; });
  for (auto h = begin; h != high_.end() && h->replicate < first + count; ++h)
    out[static_cast<size_t>(h->frame) * static_cast<size_t>(lanes) + static_cast<size_t>(h->replicate - first)] +=
        static_cast<T>(256 * h->multiple);
}

}  // namespace calib
