// The frames of the evaluated rows and the bootstrap's resamples of them
// (DESIGN section 14): a resample draws as many frames as there are, with
// replacement, and every detection of a drawn frame comes with it, so a
// resample is the number of times each frame is drawn.
//
// A figure joins the bootstrap by weighting per-frame statistics of its own
// with Weights(): sums per frame where it is a sum (the calibration figures,
// calib/bootstrap.hpp), a weighted walk over one sorted order where it needs
// an order (KS there; AP's precision-recall curve likewise: predictions in
// score order, each frame's true and false positives and ground truth
// counted with its weight).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calib/detections.hpp"

namespace calib {

// The frames (distinct `sample` values) of some rows of a detections file.
struct FrameIndex {
  std::vector<std::int64_t> sample;    // frame k's sample value, ascending
  std::vector<std::int32_t> of_row;    // frame of each row, in the rows' order
  // The rows' positions ordered by frame, then by position: the per-frame
  // statistics are gathered in this order, so that a frame's rows are
  // adjacent.
  std::vector<std::int64_t> by_frame;
  std::int64_t size() const { return static_cast<std::int64_t>(sample.size()); }
};

// The frames of `rows` of `sample` (position j of the result is rows[j]).
FrameIndex IndexFrames(const Int64Array& sample, const std::vector<Eigen::Index>& rows);

class Resamples {
 public:
  // `replicates` resamples of `num_frames` frames: resample r makes
  // num_frames uniform draws from Rng(seed, r) (Rng::Below), so that it does
  // not depend on the number of resamples, the threads or the order they
  // are made in (the first 200 of 1000 are the 200 of --bootstrap 200).
  static Resamples Draw(std::int64_t num_frames, int replicates, std::uint64_t seed);
  // Given resamples (e.g. a reference implementation's): draws[r] lists the
  // frames (0 .. num_frames - 1, FrameIndex order) resample r draws, exactly
  // num_frames of them. A usage Error naming `what`, the resample and the
  // entry otherwise.
  static Resamples FromDraws(std::int64_t num_frames,
                             const std::vector<std::vector<std::int64_t>>& draws,
                             const std::string& what);

  int replicates() const { return replicates_; }
  std::int64_t num_frames() const { return num_frames_; }
  // How many times resample r draws frame f.
  std::int64_t Count(int r, std::int64_t f) const;
  // out[f * lanes + j] = Count(first + j, f) for j < count, 0 for count <= j
  // < lanes: the weights of a block of resamples, frame by frame.
  void Weights(int first, int count, int lanes, double* out) const;
  // The same as floats (exact: every count is at most MaxCount()).
  void Weights(int first, int count, int lanes, float* out) const;
  // The largest count of any frame in any resample.
  std::int64_t MaxCount() const { return max_count_; }

 private:
  std::int64_t num_frames_ = 0;
  int replicates_ = 0;
  std::int64_t max_count_ = 0;
  // Count mod 256, frame-major ([f * replicates + r]): a block of resamples
  // reads one run per frame. Counts of 256 or more (a frame drawn that often
  // needs more than 255 frames, and is then as likely as a Poisson(1) count
  // of 256) keep their multiples of 256 in `high_`, sorted by resample.
  std::unique_ptr<std::uint8_t[]> low_;  // written whole by StoreInBlocks
  struct High {
    int replicate;
    std::int64_t frame;
    std::int64_t multiple;  // count / 256
  };
  std::vector<High> high_;

  Resamples(std::int64_t num_frames, int replicates);
  template <typename T>
  void WeightsAs(int first, int count, int lanes, T* out) const;
  // Every resample's counts from draws_of(r, add), which calls add(f) for
  // each frame f resample r draws; in blocks of resamples (in parallel:
  // every block writes its own columns of low_).
  template <typename DrawsOf>
  void StoreInBlocks(const DrawsOf& draws_of);
};

}  // namespace calib
