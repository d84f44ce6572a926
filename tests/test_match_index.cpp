// MatchIndex on inputs larger than one of its parallel blocks (16,384 rows),
// against the devkit's `accumulate` loop written out plainly here (its list
// of boxes, `sorted((score, i))[::-1]`, the scan of the sample's ground truth
// for the first smallest distance, `min_dist < dist_th`), with many ties of
// score and distance, frame indices and sparse sample values, at one thread
// and at the default count.
#include <tbb/global_control.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <tuple>
#include <vector>

#include "calib/matching.hpp"
#include "calib/simulate_raw.hpp"

namespace {

// The devkit's matches at `threshold`: per prediction row the ground-truth
// row it took (or -1) and the distance.
calib::Matches DevkitLoop(const calib::BoxSet& pred, const Eigen::ArrayXd& score, const calib::BoxSet& gt,
                          double threshold) {
  const Eigen::Index n = pred.size();
  // The devkit's list: samples in the order of their first prediction, each
  // sample's boxes in row order; i is a box's position in it.
  std::vector<std::int64_t> sample_order;
  std::map<std::int64_t, std::vector<Eigen::Index>> pred_of, gt_of;
  for (Eigen::Index r = 0; r < n; ++r) {
    if (!pred_of.count(pred.sample(r))) sample_order.push_back(pred.sample(r));
    pred_of[pred.sample(r)].push_back(r);
  }
  for (Eigen::Index g = 0; g < gt.size(); ++g) gt_of[gt.sample(g)].push_back(g);
  std::vector<Eigen::Index> list;
  for (std::int64_t s : sample_order) list.insert(list.end(), pred_of[s].begin(), pred_of[s].end());

  calib::Matches out;
  out.gt_row = calib::Int64Array::Constant(n, -1);
  out.distance = Eigen::ArrayXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<bool> taken(static_cast<size_t>(gt.size()), false);
  const int labels = std::max(pred.label.size() ? pred.label.maxCoeff() : 0, gt.label.size() ? gt.label.maxCoeff() : 0) + 1;
  for (int c = 0; c < labels; ++c) {
    std::vector<std::pair<double, size_t>> confs;  // (score, i) over this class's boxes of the list
    std::vector<Eigen::Index> class_list;
    for (Eigen::Index r : list) {
      if (pred.label(r) != c) continue;
      confs.emplace_back(score(r), class_list.size());
      class_list.push_back(r);
    }
    std::sort(confs.begin(), confs.end());
    for (auto it = confs.rbegin(); it != confs.rend(); ++it) {
      const Eigen::Index p = class_list[it->second];
      double min_dist = std::numeric_limits<double>::infinity();
      Eigen::Index match = -1;
      for (Eigen::Index g : gt_of[pred.sample(p)]) {
        if (gt.label(g) != c || taken[static_cast<size_t>(g)]) continue;
        const double dx = pred.box(p, 0) - gt.box(g, 0), dy = pred.box(p, 1) - gt.box(g, 1);
        const double d = std::sqrt(dx * dx + dy * dy);
        if (d < min_dist) {
          min_dist = d;
          match = g;
        }
      }
      if (min_dist < threshold) {
        taken[static_cast<size_t>(match)] = true;
        out.gt_row(p) = match;
        out.distance(p) = min_dist;
      }
    }
  }
  return out;
}

bool SameBits(const Eigen::ArrayXd& a, const Eigen::ArrayXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0;
}

// A simulated split with scores and centres rounded (ties of score and of
// distance everywhere), its samples optionally spread far apart.
struct Input {
  calib::BoxSet pred, gt;
  Eigen::ArrayXd score;
  int labels = 0;
};

Input Simulated(int samples, bool sparse_samples) {
  calib::SimulationOptions sim;
  sim.samples = samples;
  sim.seed = 11;
  const calib::RawDetections raw = calib::SimulateRawSplit(sim, -1, 0);
  Input in;
  in.pred = static_cast<const calib::BoxSet&>(raw.predictions);
  in.gt = static_cast<const calib::BoxSet&>(raw.ground_truth);
  in.score = (raw.predictions.score * 20).round() / 20;
  for (calib::BoxSet* b : {&in.pred, &in.gt}) {
    b->box.col(0) = (b->box.col(0) * 2).round() / 2;
    b->box.col(1) = (b->box.col(1) * 2).round() / 2;
    if (sparse_samples) b->sample = b->sample * 1000003 - 7;
  }
  in.labels = static_cast<int>(raw.class_names.size());
  return in;
}

}  // namespace

TEST_CASE("MatchIndex equals the devkit's loop on inputs of many blocks, at any thread count", "[match][detection]") {
  const std::vector<double> thresholds = {0.5, 1.0, 2.0, 4.0};
  for (const bool sparse : {false, true}) {
    const Input in = Simulated(2000, sparse);
    INFO((sparse ? "sparse" : "dense") << " sample values, " << in.pred.size() << " predictions, " << in.gt.size()
                                       << " ground-truth boxes");
    REQUIRE(in.pred.size() > 3 * (1 << 14));  // several of IndexRuns' blocks
    std::vector<calib::Matches> one_thread;
    {
      const tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
      const calib::MatchIndex index(in.pred, in.score, in.gt, in.labels);
      one_thread = index.Match(thresholds);
    }
    const calib::MatchIndex index(in.pred, in.score, in.gt, in.labels);
    const std::vector<calib::Matches> many = index.Match(thresholds);
    for (size_t t = 0; t < thresholds.size(); ++t) {
      INFO("threshold " << thresholds[t]);
      const calib::Matches expected = DevkitLoop(in.pred, in.score, in.gt, thresholds[t]);
      CHECK((many[t].gt_row == expected.gt_row).all());
      CHECK(SameBits(many[t].distance, expected.distance));
      CHECK((one_thread[t].gt_row == many[t].gt_row).all());
      CHECK(SameBits(one_thread[t].distance, many[t].distance));
      CHECK((expected.gt_row >= 0).count() > 1000);  // the loop matched: the comparison is not vacuous
    }
  }
}
