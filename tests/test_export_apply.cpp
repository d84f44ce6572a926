// The golden vectors of every export are what `calib apply` computes: the
// deployment fixtures' inputs (tests/deploy/generate.cmake) go into a
// detections file, `calib apply` calibrates it with the full artefact, and
// its score_calibrated / var_calibrated must equal the exported expectations.
// Also the errors of `calib export`.
#include <catch2/catch.hpp>
#include <fstream>

#include "calib/calibrators.hpp"
#include "calib/io/detections_file.hpp"
#include "support.hpp"

namespace {

using nlohmann::json;

const std::string kDeploy = CALIB_DEPLOY_DIR;

std::vector<std::string> DeployIds() {
  std::vector<std::string> ids;
  std::ifstream in(kDeploy + "/cases.inc");
  std::string line;
  while (std::getline(in, line)) {
    const auto open = line.find('('), comma = line.find(',');
    if (open != std::string::npos && comma != std::string::npos)
      ids.push_back(line.substr(open + 1, comma - open - 1));
  }
  return ids;
}

// A detections file holding the golden inputs of one export.
calib::Detections GoldenDetections(const json& artefact, const json& golden) {
  const json& in = golden["inputs"];
  const auto n = static_cast<Eigen::Index>(golden["n"].get<size_t>());
  calib::Detections d;
  d.class_names = artefact["class_names"].get<std::vector<std::string>>();
  d.sample.resize(n);
  d.label.resize(n);
  d.logit.resize(n);
  d.matched = calib::ByteArray::Zero(n);
  d.center_dist = Eigen::ArrayXd::Constant(n, std::nan(""));
  const bool regression = artefact["task"] == "regression";
  const std::string density_input = golden["density_input"];
  if (density_input == "raw") d.density = Eigen::ArrayXd(n);
  if (density_input == "z_dens") d.z_dens = Eigen::ArrayXd(n);
  if (regression) {
    d.ego_dist = Eigen::ArrayXd(n);
    d.mean = calib::BoxArray::Zero(n, calib::kBoxDims);
    d.var = calib::BoxArray(n, calib::kBoxDims);
    d.gt = calib::BoxArray::Constant(n, calib::kBoxDims, std::nan(""));
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto j = static_cast<size_t>(i);
    d.sample(i) = i;
    d.label(i) = in["label"][j].get<int>();
    d.logit(i) = regression ? 0.0 : in["logit"][j].get<double>();
    if (d.density) (*d.density)(i) = in["density"][j].get<double>();
    if (d.z_dens) (*d.z_dens)(i) = in["density"][j].get<double>();
    if (regression) {
      (*d.ego_dist)(i) = in["ego_dist"][j].get<double>();
      for (int k = 0; k < calib::kBoxDims; ++k) (*d.var)(i, k) = in["var"][j][static_cast<size_t>(k)].get<double>();
    }
  }
  return d;
}

}  // namespace

TEST_CASE("export: golden vectors equal calib apply's outputs for every method x scope") {
  const auto ids = DeployIds();
  // Both scopes of every method of the table, and two z_dens copies.
  REQUIRE(ids.size() == 2 * (calib::kAllClsMethods.size() + calib::kAllRegMethods.size()) + 2);
  const auto dir = calib::test::TempDir("export_apply");
  for (const std::string& id : ids) {
    INFO(id);
    const json minimal = calib::test::LoadJson(kDeploy + "/" + id + ".min.json");
    const json& golden = minimal["fits"][0]["golden"];
    const auto data = dir / (id + ".h5");
    const auto out = dir / (id + ".out.h5");
    calib::io::WriteDetections(data, GoldenDetections(minimal, golden));
    // The full artefact at the exported threshold, and the minimal export.
    for (const std::string& artefact : {kDeploy + "/" + id + ".json", kDeploy + "/" + id + ".min.json"}) {
      const auto r = calib::test::RunCalib("apply --data '" + data.string() + "' --artefact '" +
                                           artefact + "' --threshold 0.3 --out '" + out.string() + "'");
      REQUIRE(r.exit_status == 0);
      const calib::Detections applied = calib::io::ReadDetections(out);
      double worst = 0.0;
      if (minimal["task"] == "classification") {
        REQUIRE(applied.score_calibrated);
        for (Eigen::Index i = 0; i < applied.size(); ++i)
          worst = std::max(worst, std::fabs((*applied.score_calibrated)(i) -
                                            golden["expected"]["confidence"][static_cast<size_t>(i)].get<double>()));
      } else {
        REQUIRE(applied.var_calibrated);
        for (Eigen::Index i = 0; i < applied.size(); ++i)
          for (int k = 0; k < calib::kBoxDims; ++k)
            worst = std::max(worst, std::fabs((*applied.var_calibrated)(i, k) -
                                              golden["expected"]["var_calibrated"][static_cast<size_t>(i)][static_cast<size_t>(k)].get<double>()));
      }
      CHECK(worst <= 1e-12);
    }
  }
}

TEST_CASE("export: the minimal JSON keeps what applying needs and drops the rest") {
  const json full = calib::test::LoadJson(kDeploy + "/cls_da_ps_classwise.json");
  const json minimal = calib::test::LoadJson(kDeploy + "/cls_da_ps_classwise.min.json");
  REQUIRE(full["fits"].size() == 2);
  REQUIRE(minimal["fits"].size() == 1);
  const json& f = full["fits"][1];
  const json& m = minimal["fits"][0];
  CHECK(m["threshold"] == 0.3);
  CHECK(m["global"] == f["global"]);
  CHECK(m["density"] == f["density"]);
  for (const auto& [name, c] : f["classes"].items()) {
    INFO(name);
    CHECK(m["classes"][name]["params"] == c["params"]);
    CHECK(m["classes"][name]["fallback"] == c["fallback"]);
    CHECK_FALSE(m["classes"][name].contains("fit"));
  }
  CHECK_FALSE(m["fit"].contains("settings"));
  CHECK(m["fit"]["objective_value"] == f["fit"]["objective_value"]);
  CHECK_FALSE(minimal["input"].contains("path"));
  CHECK(minimal["exported_from"]["sha256"].get<std::string>().size() == 64);
  CHECK(m["golden"]["density_input"] == "raw");
}

TEST_CASE("export: flag and input errors name the flag and exit 2 or 3") {
  const std::string art = kDeploy + "/cls_ts_global.json";
  const auto dir = calib::test::TempDir("export_errors");
  const std::string out = (dir / "x.hpp").string();
  auto r = calib::test::RunCalib("export --artefact '" + art + "' --format yaml --out '" + out + "'");
  CHECK(r.exit_status == 2);
  CHECK_THAT(r.output, Catch::Contains("--format 'yaml': expected c-header, json or onnx"));
  r = calib::test::RunCalib("export --artefact '" + art + "' --format c-header --out '" + out + "'");
  CHECK(r.exit_status == 2);
  CHECK_THAT(r.output, Catch::Contains("a c-header holds one fit") && Catch::Contains("grid 0.1,0.3"));
  r = calib::test::RunCalib("export --artefact '" + art + "' --format c-header --threshold 0.2 --out '" + out + "'");
  CHECK(r.exit_status == 2);
  CHECK_THAT(r.output, Catch::Contains("--threshold 0.2") && Catch::Contains("its grid is 0.1,0.3"));
  r = calib::test::RunCalib("export --artefact '" + art + "' --format c-header --threshold 0.3 --namespace 9bad --out '" + out + "'");
  CHECK(r.exit_status == 2);
  CHECK_THAT(r.output, Catch::Contains("--namespace '9bad'"));
  for (const char* bad : {"int", "a::std", "calib::runtime", "_X", "a__b", "a::", "a b"}) {
    INFO(bad);
    r = calib::test::RunCalib("export --artefact '" + art + "' --format c-header --threshold 0.3 --namespace '" +
                              bad + "' --out '" + out + "'");
    CHECK(r.exit_status == 2);
  }
  r = calib::test::RunCalib("export --artefact '" + art + "' --format json --namespace ns --out '" + out + "'");
  CHECK(r.exit_status == 2);
  // A parameter outside its method's bounds (one whose map would overflow) is
  // refused when read, naming the artefact, the member and the bounds.
  json overflow = calib::test::LoadJson(kDeploy + "/reg_ts_global.json");
  for (auto& [name, p] : overflow["fits"][1]["global"]["params"].items()) {
    (void)name;
    p["T"] = 5e-324;
  }
  const auto overflow_path = dir / "overflow.json";
  std::ofstream(overflow_path) << overflow.dump();
  r = calib::test::RunCalib("export --artefact '" + overflow_path.string() +
                            "' --format c-header --threshold 0.3 --out '" + out + "'");
  CHECK(r.exit_status == 3);
  CHECK_THAT(r.output, Catch::Contains("overflow.json: fits[1].global.params.x.T: is 4.9406564584124654e-324, "
                                       "outside the bounds [0.01, 100] of T of TS") &&
                           Catch::Contains("refit it"));
  r = calib::test::RunCalib("export --artefact '" + (dir / "missing.json").string() + "' --format json --out '" + out + "'");
  CHECK(r.exit_status == 3);
  CHECK_THAT(r.output, Catch::Contains("missing.json: cannot open the artefact"));
  CHECK_FALSE(std::filesystem::exists(out));
  // Without --threshold a JSON export keeps every fit, each with its golden vectors.
  r = calib::test::RunCalib("export --artefact '" + art + "' --format json --out '" + out + "'");
  REQUIRE(r.exit_status == 0);
  const json all = calib::test::LoadJson(out);
  REQUIRE(all["fits"].size() == 2);
  CHECK(all["fits"][0]["golden"]["n"] == 350);  // 10 classes x (11 logits + 24 random)
  // --out - writes the header to standard output.
  r = calib::test::RunCalib("export --artefact '" + art + "' --format c-header --threshold 0.1 --namespace a::b --out -");
  REQUIRE(r.exit_status == 0);
  CHECK_THAT(r.output, Catch::Contains("namespace a::b {") && Catch::Contains("kThreshold = 0.1;"));
}

TEST_CASE("export: the ONNX flags are checked together, each error naming its flag", "[onnx]") {
  const std::string art = kDeploy + "/cls_ts_classwise.json";
  const auto dir = calib::test::TempDir("export_onnx_flags");
  const std::string out = (dir / "x.onnx").string();
  const std::string base = "export --artefact '" + art + "' --out '" + out + "' ";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--format onnx", "--threshold: an ONNX model holds one fit"},
      {"--format onnx --threshold 0.3 --precision half", "--precision 'half': expected float32"},
      {"--format json --precision float64", "--precision: only an ONNX export"},
      {"--format c-header --threshold 0.3 --append-to d.onnx --connect logit=x", "--append-to: only an ONNX export"},
      {"--format onnx --threshold 0.3 --connect logit=x", "--connect: feeds the calibrator from a model's tensors"},
      {"--format onnx --threshold 0.3 --append-to d.onnx", "--append-to d.onnx: say which tensors"},
      {"--format onnx --threshold 0.3 --namespace ns", "--namespace: only a c-header export"},
  };
  for (const auto& [flags, message] : cases) {
    INFO(flags);
    const auto r = calib::test::RunCalib(base + flags);
    CHECK(r.exit_status == 2);
    CHECK_THAT(r.output, Catch::Contains(message));
  }
  CHECK_FALSE(std::filesystem::exists(out));
  // A standalone model is one ModelProto: the bytes are what the exporter wrote, every run.
  const auto one = dir / "one.onnx", two = dir / "two.onnx";
  REQUIRE(calib::test::RunCalib("export --artefact '" + art + "' --format onnx --threshold 0.3 --out '" + one.string() + "'").exit_status == 0);
  REQUIRE(calib::test::RunCalib("export --artefact '" + art + "' --format onnx --threshold 0.3 --out '" + two.string() + "'").exit_status == 0);
  auto bytes = [](const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  CHECK(bytes(one).size() > 1000);
  CHECK(bytes(one) == bytes(two));
  // --out over the model it appends to is refused before anything is written.
  const auto r = calib::test::RunCalib("export --artefact '" + art + "' --format onnx --threshold 0.3 --append-to '" +
                                       one.string() + "' --connect logit=logit --out '" + one.string() + "'");
  CHECK(r.exit_status == 2);
  CHECK_THAT(r.output, Catch::Contains("--out"));
  CHECK(bytes(one) == bytes(two));
}
