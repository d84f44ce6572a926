#include "nuscenes_fixture.hpp"

#include <fstream>
#include <limits>

#include "calib/nuscenes_benchmark.hpp"

namespace calib::test {
namespace {

using ordered = nlohmann::ordered_json;

ordered ReadOrdered(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  // The fixtures write NaN velocities as the NaN literal, which nlohmann
  // does not read: the test reads them as null.
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t at = text.find("NaN"); at != std::string::npos; at = text.find("NaN", at)) text.replace(at, 3, "null");
  return ordered::parse(text);
}

double Number(const ordered& v) {
  return v.is_null() ? std::numeric_limits<double>::quiet_NaN() : v.get<double>();
}

int AttributeIndex(const std::string& name) {
  if (name.empty()) return -1;
  const auto& names = nuscenes::AttributeNames();
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return static_cast<int>(k);
  throw std::runtime_error("unknown attribute " + name);
}

// One box into row i of `b` (resized by the caller).
void PutBox(const ordered& j, const std::vector<double>& pose, Eigen::Index i, BoxSet& b) {
  const auto& t = j["translation"];
  const auto& s = j["size"];
  const auto& r = j["rotation"];
  b.box.row(i) << t[0].get<double>(), t[1].get<double>(), t[2].get<double>(), s[1].get<double>(),
      s[0].get<double>(), s[2].get<double>(),
      QuaternionYaw(r[0].get<double>(), r[1].get<double>(), r[2].get<double>(), r[3].get<double>());
  b.velocity.row(i) << Number(j["velocity"][0]), Number(j["velocity"][1]);
  b.label(i) = *nuscenes::ClassIndex(j["detection_name"].get<std::string>());
  b.attribute(i) = AttributeIndex(j["attribute_name"].get<std::string>());
  b.ego_offset.row(i) << t[0].get<double>() - pose[0], t[1].get<double>() - pose[1];
}

void Resize(BoxSet& b, Eigen::Index n) {
  b.sample.resize(n);
  b.label.resize(n);
  b.box.resize(n, kBoxDims);
  b.velocity.resize(n, 2);
  b.attribute.resize(n);
  b.ego_offset.resize(n, 2);
}

}  // namespace

std::filesystem::path NuScenesFixtureDir() { return std::filesystem::path(CALIB_GOLDEN_DIR) / ".." / "nuscenes" / "data"; }

std::vector<std::string> NuScenesScenarios() {
  return {"ties", "class_range", "class_range_none", "num_pts", "missing_classes", "barrier_cone",
          "missing_velocity_attribute", "duplicates", "threshold_boundary", "zero_scores_quaternions",
          "random_small", "random_medium", "random_large"};
}

NuScenesFixture LoadNuScenesFixture(const std::string& name) {
  const auto dir = NuScenesFixtureDir();
  NuScenesFixture f;
  {
    std::ifstream in(dir / (name + ".expected.json"));
    f.expected = nlohmann::json::parse(in);
  }
  f.class_range = f.expected["class_range"] != "none";
  const ordered results = ReadOrdered(dir / (name + ".results.json"))["results"];
  const ordered gt = ReadOrdered(dir / (name + ".gt.json"));
  for (const auto& c : nuscenes::DetectionClasses()) f.raw.class_names.emplace_back(c.name);
  f.raw.attribute_names = nuscenes::AttributeNames();
  std::vector<std::string> tokens;
  Eigen::Index n_pred = 0, n_gt = 0;
  for (const auto& [token, boxes] : results.items()) {
    tokens.push_back(token);
    n_pred += static_cast<Eigen::Index>(boxes.size());
    n_gt += static_cast<Eigen::Index>(gt.at(token).size());
  }
  f.raw.sample_tokens = tokens;
  Predictions& p = f.raw.predictions;
  GroundTruth& g = f.raw.ground_truth;
  Resize(p, n_pred);
  p.score.resize(n_pred);
  Resize(g, n_gt);
  g.num_pts.resize(n_gt);
  Eigen::Index ip = 0, ig = 0;
  for (size_t s = 0; s < tokens.size(); ++s) {
    const std::vector<double> pose = f.expected["ego_poses"][tokens[s]].get<std::vector<double>>();
    int k = 0;
    for (const auto& b : results[tokens[s]]) {
      PutBox(b, pose, ip, p);
      p.sample(ip) = static_cast<std::int64_t>(s);
      p.score(ip) = b["detection_score"].get<double>();
      f.pred_key.emplace_back(tokens[s], k++);
      ++ip;
    }
    k = 0;
    for (const auto& b : gt[tokens[s]]) {
      PutBox(b, pose, ig, g);
      g.sample(ig) = static_cast<std::int64_t>(s);
      g.num_pts(ig) = b["num_pts"].get<int>();
      f.gt_key.emplace_back(tokens[s], k++);
      ++ig;
    }
  }
  return f;
}

}  // namespace calib::test
