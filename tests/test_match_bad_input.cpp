// Bad raw input (issue 27, item 5): calib match exits 3 naming the file,
// the sample token or row, the field and the rule, and writes nothing.
#include <H5Cpp.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "nuscenes_fixture.hpp"
#include "support.hpp"

namespace fs = std::filesystem;

namespace {

std::string ReadText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// `text` with its first `from` replaced by `to` (which must be there).
std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

struct Case {
  std::string name;
  std::string results, gt;  // JSON texts
  std::vector<std::string> fragments;
};

// Runs calib match on the texts: exit 3, every fragment in the message, no output.
void ExpectRefused(const fs::path& dir, const Case& c) {
  INFO("case " << c.name);
  const fs::path results = dir / (c.name + ".results.json"), gt = dir / (c.name + ".gt.json"),
                 out = dir / (c.name + ".out.h5");
  WriteText(results, c.results);
  WriteText(gt, c.gt);
  const auto r = calib::test::RunCalib("match --pred '" + results.string() + "' --gt '" + gt.string() +
                                       "' --out '" + out.string() + "'");
  INFO(r.output);
  CHECK(r.exit_status == 3);
  for (const auto& f : c.fragments) CHECK(r.output.find(f) != std::string::npos);
  CHECK(!fs::exists(out));
}

void ExpectRefusedHdf5(const fs::path& pred, const fs::path& out, std::initializer_list<std::string> fragments) {
  const auto r = calib::test::RunCalib("match --pred '" + pred.string() + "' --out '" + out.string() + "'");
  INFO(r.output);
  CHECK(r.exit_status == 3);
  for (const auto& f : fragments) CHECK(r.output.find(f) != std::string::npos);
  CHECK(!fs::exists(out));
}

const std::string kBox =
    R"({"translation": [110.75, 200.0, 0.5], "size": [1.9, 4.6, 1.7], "rotation": [1.0, 0.0, 0.0, 0.0], )"
    R"("velocity": [0.0, 0.0], "detection_name": "car", "attribute_name": "vehicle.moving", "detection_score": 0.5})";

}  // namespace

TEST_CASE("bad nuScenes JSON is refused with exit 3, naming where, and nothing is written", "[match][bad-input]") {
  const fs::path dir = calib::test::TempDir("match_bad_json");
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  const std::string results = ReadText(fixtures / "ties.results.json");
  const std::string gt = ReadText(fixtures / "ties.gt.json");
  std::string many = R"({"meta": {}, "results": {"s-a": [)";
  for (int k = 0; k < 501; ++k) many += (k ? ", " : "") + kBox;
  many += R"(], "s-b": []}})";

  const std::vector<Case> cases = {
      {"unknown_class", Replace(results, R"("detection_name": "car")", R"("detection_name": "tram")"), gt,
       {"unknown_class.results.json", "sample 's-a'", "box 0", "detection_name", "'tram' is not a nuScenes detection class"}},
      {"nan_translation", Replace(results, "[110.75, 200.0, 0.5]", "[NaN, 200.0, 0.5]"), gt,
       {"sample 's-a'", "box 0", "'translation'", "NaN", "finite"}},
      {"infinite_size", Replace(results, R"("size": [1.9, 4.6, 1.7])", R"("size": [Infinity, 4.6, 1.7])"), gt,
       {"sample 's-a'", "box 0", "'size'", "Infinity"}},
      {"zero_size", Replace(results, R"("size": [1.9, 4.6, 1.7])", R"("size": [1.9, 0.0, 1.7])"), gt,
       {"box 0", "'size'", "sizes must be positive"}},
      {"negative_size_gt", results, Replace(gt, R"("size": [1.9, 4.6, 1.7])", R"("size": [-1.9, 4.6, 1.7])"),
       {".gt.json", "sample 's-a'", "box 0", "'size'", "positive"}},
      {"zero_quaternion", Replace(results, "[1.0, 0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0, 0.0]"), gt,
       {"box 0", "'rotation'", "zero quaternion"}},
      {"sample_missing_from_gt", results, Replace(gt, R"("s-b": [)", R"("s-c": [)"),
       {"sample 's-c'", "same samples"}},
      {"sample_missing_from_gt_list", Replace(results, R"("results": {)", R"("results": {"s-z": [], )"), gt,
       {"sample 's-z'", "same samples"}},
      {"more_than_500", many, gt, {"sample 's-a'", "501 predictions", "at most 500"}},
      {"duplicate_token", Replace(results, R"("s-b": [)", R"("s-a": [)"), gt,
       {"sample 's-a'", "appears twice"}},
      {"truncated", results.substr(0, results.size() / 2), gt, {"truncated.results.json", "JSON"}},
      {"not_utf8", Replace(results, "vehicle.moving", "vehicle.mov\xff\xfeng"), gt, {"UTF-8"}},
      {"number_out_of_range", Replace(results, "110.75", "1e400"), gt,
       {"box 0", "'translation'", "out of range"}},
      {"score_missing", Replace(results, R"(, "detection_score": 0.5)", ""), gt, {"box 0", "detection_score", "missing"}},
      {"unknown_attribute", Replace(results, "vehicle.moving", "vehicle.flying"), gt,
       {"attribute_name", "'vehicle.flying'"}},
      {"not_json", "this is not JSON", gt, {"not_json.results.json"}},
  };
  for (const Case& c : cases) ExpectRefused(dir, c);
}

TEST_CASE("a query_index past its dataset is refused", "[match][bad-input]") {
  const fs::path dir = calib::test::TempDir("match_bad_query");
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  // Every box gets a query_index; the last one points past /query's 8 rows.
  std::string results = ReadText(fixtures / "ties.results.json");
  int k = 0;
  for (size_t at = results.find(R"("sample_token")"); at != std::string::npos;
       at = results.find(R"("sample_token")", at + 20)) {
    const std::string key = R"("query_index": )" + std::to_string(k == 7 ? 8 : k) + ", ";
    results.insert(at, key);
    at += key.size();
    ++k;
  }
  REQUIRE(k == 8);
  const fs::path query = dir / "query.h5";
  {
    H5::H5File f(query.string(), H5F_ACC_TRUNC);
    const hsize_t dims[2] = {8, 4};
    std::vector<float> values(32, 0.5f);
    f.createDataSet("query", H5::PredType::IEEE_F32LE, H5::DataSpace(2, dims))
        .write(values.data(), H5::PredType::NATIVE_FLOAT);
  }
  WriteText(dir / "q.results.json", results);
  const fs::path out = dir / "out.h5";
  const auto r = calib::test::RunCalib("match --pred '" + (dir / "q.results.json").string() + "' --gt '" +
                                       (fixtures / "ties.gt.json").string() + "' --query '" + query.string() +
                                       "' --out '" + out.string() + "'");
  INFO(r.output);
  CHECK(r.exit_status == 3);
  CHECK(r.output.find("query_index 8 is past the 8 rows of /query") != std::string::npos);
  CHECK(!fs::exists(out));
  // With every index in range the features land in the detections file.
  WriteText(dir / "ok.results.json", Replace(results, R"("query_index": 8)", R"("query_index": 7)"));
  const auto ok = calib::test::RunCalib("match --pred '" + (dir / "ok.results.json").string() + "' --gt '" +
                                        (fixtures / "ties.gt.json").string() + "' --query '" + query.string() +
                                        "' --out '" + out.string() + "'");
  INFO(ok.output);
  CHECK(ok.exit_status == 0);
  H5::H5File f(out.string(), H5F_ACC_RDONLY);
  CHECK(f.nameExists("/detections/query"));
}

TEST_CASE("an HDF5 predictions file that breaks section 11 is refused", "[match][bad-input]") {
  const fs::path dir = calib::test::TempDir("match_bad_hdf5");
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  const calib::RawDetections good =
      calib::io::ReadNuScenesJson(fixtures / "random_small.results.json", fixtures / "random_small.gt.json");
  const auto write = [&](const std::string& name, const calib::RawDetections& raw) {
    const fs::path p = dir / (name + ".h5");
    calib::io::WritePredictionsFile(p, raw);
    return p;
  };
  const fs::path out = dir / "out.h5";
  {
    calib::RawDetections raw = good;
    raw.predictions.box(3, 0) = std::nan("");
    ExpectRefusedHdf5(write("nan_box", raw), out, {"nan_box.h5", "'/predictions/box', row 3", "column 0 (x)", "finite"});
  }
  {
    calib::RawDetections raw = good;
    raw.ground_truth.box(5, 4) = 0.0;
    ExpectRefusedHdf5(write("zero_width", raw), out, {"'/ground_truth/box', row 5", "column 4 (w)", "positive"});
  }
  {
    calib::RawDetections raw = good;
    raw.class_names[2] = "tram";
    ExpectRefusedHdf5(write("unknown_class", raw), out, {"class_names", "'tram'", "not a nuScenes detection class"});
  }
  {
    calib::RawDetections raw = good;
    raw.sample_tokens[4] = raw.sample_tokens[1];
    ExpectRefusedHdf5(write("duplicate_token", raw), out, {"'/samples/token', row 4", "appears twice"});
  }
  {
    calib::RawDetections raw = good;
    raw.predictions.sample.setZero();  // 169 predictions in one sample is fine; make 501
    calib::RawDetections many = raw;
    const Eigen::Index n = raw.predictions.size();
    auto& p = many.predictions;
    const Eigen::Index m = 3 * n + 10;
    p.sample = calib::Int64Array::Zero(m);
    p.label = Eigen::ArrayXi::Zero(m);
    p.box = raw.predictions.box.colwise().replicate(1).row(0).replicate(m, 1);
    p.velocity = calib::VelocityArray::Zero(m, 2);
    p.attribute = Eigen::ArrayXi::Constant(m, -1);
    p.ego_offset = calib::EgoOffsetArray::Zero(m, 2);
    p.score = Eigen::ArrayXd::Constant(m, 0.5);
    p.logit.reset();
    REQUIRE(m > 500);
    ExpectRefusedHdf5(write("more_than_500", many), out, {"sample '", "predictions", "at most 500"});
  }
  {
    // Shapes: box [N, 6], a label column of another length.
    const fs::path p = write("box_shape", good);
    {
      H5::H5File f(p.string(), H5F_ACC_RDWR);
      H5::Group g = f.openGroup("predictions");
      g.unlink("box");
      const hsize_t dims[2] = {static_cast<hsize_t>(good.predictions.size()), 6};
      std::vector<double> zeros(dims[0] * 6, 1.0);
      g.createDataSet("box", H5::PredType::IEEE_F64LE, H5::DataSpace(2, dims)).write(zeros.data(), H5::PredType::NATIVE_DOUBLE);
    }
    ExpectRefusedHdf5(p, out, {"'/predictions/box'", "has shape [169, 6] but must be [169, 7]"});
    const fs::path q = write("label_length", good);
    {
      H5::H5File f(q.string(), H5F_ACC_RDWR);
      H5::Group g = f.openGroup("predictions");
      g.unlink("sample");
      const hsize_t dims[1] = {3};
      const std::int64_t v[3] = {0, 0, 0};
      g.createDataSet("sample", H5::PredType::STD_I64LE, H5::DataSpace(1, dims)).write(v, H5::PredType::NATIVE_INT64);
    }
    ExpectRefusedHdf5(q, out, {"'/predictions/sample'", "has shape [3] but must be [169]"});
    const fs::path s = write("no_group", good);
    {
      H5::H5File f(s.string(), H5F_ACC_RDWR);
      f.unlink("predictions");
    }
    ExpectRefusedHdf5(s, out, {"the group /predictions is missing"});
  }
  {
    // A ground truth file over other samples than the predictions'.
    calib::RawDetections gt_only = good;
    gt_only.sample_tokens[0] = "another-sample";
    const fs::path gt = write("other_samples", gt_only);
    const fs::path pred = write("good", good);
    const auto r = calib::test::RunCalib("match --pred '" + pred.string() + "' --gt '" + gt.string() + "' --out '" +
                                         out.string() + "'");
    INFO(r.output);
    CHECK(r.exit_status == 3);
    CHECK(r.output.find("sample 'another-sample'") != std::string::npos);
    CHECK(r.output.find("same samples") != std::string::npos);
    CHECK(!fs::exists(out));
  }
}

TEST_CASE("calib match's usage errors exit 2 naming the flag", "[match][bad-input]") {
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  const fs::path dir = calib::test::TempDir("match_usage");
  const auto r1 = calib::test::RunCalib("match --pred '" + (fixtures / "ties.results.json").string() + "' --out '" +
                                        (dir / "o.h5").string() + "'");
  CHECK(r1.exit_status == 2);
  CHECK(r1.output.find("--gt") != std::string::npos);
  const auto r2 = calib::test::RunCalib("match --pred '" + (fixtures / "ties.results.json").string() + "' --gt '" +
                                        (fixtures / "ties.gt.json").string() + "' --class-range wide --out '" +
                                        (dir / "o.h5").string() + "'");
  CHECK(r2.exit_status == 2);
  CHECK(r2.output.find("--class-range") != std::string::npos);
  const auto r3 = calib::test::RunCalib("match --pred '" + (fixtures / "ties.results.json").string() + "' --gt '" +
                                        (fixtures / "ties.gt.json").string() + "' --match-distance 0 --out '" +
                                        (dir / "o.h5").string() + "'");
  CHECK(r3.exit_status == 2);
  CHECK(r3.output.find("--match-distance") != std::string::npos);
  CHECK(!fs::exists(dir / "o.h5"));
}

TEST_CASE("a predictions file read by three children reports what a read in one process reports",
          "[match][bad-input]") {
  // The guarded read splits a predictions file with ground truth between
  // three children (the header and /predictions up to logit; var onwards;
  // /ground_truth). Files with two faults, in two stretches or both in one,
  // must name the fault a sequential read meets first.
  const fs::path dir = calib::test::TempDir("match_two_children");
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  const calib::RawDetections good =
      calib::io::ReadNuScenesJson(fixtures / "random_small.results.json", fixtures / "random_small.gt.json");
  const hsize_t n = static_cast<hsize_t>(good.predictions.size());
  const hsize_t g = static_cast<hsize_t>(good.ground_truth.size());
  // Replaces group/name by a [rows, cols] dataset of ones (cols 0: rank 1).
  const auto replace = [](H5::H5File& f, const std::string& group, const std::string& name, hsize_t rows,
                          hsize_t cols) {
    H5::Group grp = f.openGroup(group);
    if (grp.nameExists(name)) grp.unlink(name);
    const hsize_t dims[2] = {rows, cols};
    std::vector<double> ones(rows * std::max<hsize_t>(cols, 1), 1.0);
    grp.createDataSet(name, H5::PredType::IEEE_F64LE, H5::DataSpace(cols == 0 ? 1 : 2, dims))
        .write(ones.data(), H5::PredType::NATIVE_DOUBLE);
  };
  struct TwoFaults {
    std::string name;
    std::function<void(H5::H5File&)> edit;
    std::string expected;  // the fault a sequential read meets first
  };
  const std::vector<TwoFaults> cases = {
      {"var_and_density", [&](H5::H5File& f) { replace(f, "predictions", "var", n, 5); replace(f, "predictions", "density", 4, 0); },
       "'/predictions/var'"},
      {"box_and_var", [&](H5::H5File& f) { replace(f, "predictions", "box", n, 6); replace(f, "predictions", "var", n, 5); },
       "'/predictions/box'"},
      {"logit_and_gt", [&](H5::H5File& f) { replace(f, "predictions", "logit", 3, 0); replace(f, "ground_truth", "box", g, 6); },
       "'/predictions/logit'"},
      {"var_and_gt", [&](H5::H5File& f) { replace(f, "predictions", "var", n, 5); replace(f, "ground_truth", "box", g, 6); },
       "'/predictions/var'"},
      {"density_and_gt", [&](H5::H5File& f) { replace(f, "predictions", "density", 4, 0); replace(f, "ground_truth", "velocity", g, 3); },
       "'/predictions/density'"},
      {"gt_only", [&](H5::H5File& f) { replace(f, "ground_truth", "box", g, 6); }, "'/ground_truth/box'"},
      {"no_predictions", [&](H5::H5File& f) { f.unlink("predictions"); replace(f, "ground_truth", "box", g, 6); },
       "the group /predictions is missing"},
  };
  for (const TwoFaults& c : cases) {
    INFO("case " << c.name);
    const fs::path p = dir / (c.name + ".h5");
    calib::io::WritePredictionsFile(p, good);
    {
      H5::H5File f(p.string(), H5F_ACC_RDWR);
      c.edit(f);
    }
    std::string guarded, sequential;
    try {
      calib::io::ReadPredictionsFile(p);
    } catch (const calib::Error& e) {
      guarded = e.what();
    }
    calib::io::RawReadOptions in_process;
    in_process.preflight = calib::io::Preflight::kNone;
    try {
      calib::io::ReadPredictionsFile(p, in_process);
    } catch (const calib::Error& e) {
      sequential = e.what();
    }
    INFO(guarded);
    CHECK(guarded.find(c.expected) != std::string::npos);
    CHECK(guarded == sequential);
    const auto r = calib::test::RunCalib("match --pred '" + p.string() + "' --out '" + (dir / "out.h5").string() + "'");
    CHECK(r.exit_status == 3);
    CHECK(r.output.find(c.expected) != std::string::npos);
    CHECK(!fs::exists(dir / "out.h5"));
  }
}

TEST_CASE("the predictions' value rules name the first bad row, in one pass or in parallel blocks",
          "[match][bad-input]") {
  // A large set (several 65,536-row blocks) whose every value is valid, then
  // one bad value per rule deep inside: the serial and the parallel checks
  // name the same dataset, row and rule, and the reader refuses the file.
  const Eigen::Index n = 200'003;
  calib::Predictions p;
  p.sample = calib::Int64Array::Zero(n);
  p.label = Eigen::ArrayXi::Zero(n);
  p.box = calib::BoxArray::Constant(n, calib::kBoxDims, 1.0);
  p.velocity = calib::VelocityArray::Zero(n, 2);
  p.attribute = Eigen::ArrayXi::Constant(n, -1);
  p.ego_offset = calib::EgoOffsetArray::Zero(n, 2);
  p.score = Eigen::ArrayXd::Constant(n, 0.5);
  p.logit = Eigen::ArrayXd::Zero(n);
  p.var = calib::BoxArray::Constant(n, calib::kBoxDims, 0.25);
  p.density = Eigen::ArrayXd::Constant(n, 0.5);
  p.z_dens = Eigen::ArrayXd::Zero(n);
  using calib::RowPasses;
  CHECK(!calib::FindPredictionViolation(p, 10, 0, RowPasses::kSerial));
  CHECK(!calib::FindPredictionViolation(p, 10, 0, RowPasses::kParallel));
  struct Bad {
    std::function<void(calib::Predictions&)> edit;
    std::string dataset;
    Eigen::Index row;
    std::string rule;
  };
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<Bad> cases = {
      {[](calib::Predictions& q) { q.score(150'001) = 1.5; }, "predictions/score", 150'001, "must lie in [0, 1]"},
      {[](calib::Predictions& q) { q.score(70'000) = -0.0001; q.score(190'000) = 2; }, "predictions/score", 70'000, "[0, 1]"},
      {[&](calib::Predictions& q) { (*q.logit)(131'072) = inf; }, "predictions/logit", 131'072, "must be finite"},
      {[](calib::Predictions& q) { (*q.var)(65'536, 3) = 0.0; }, "predictions/var", 65'536, "column 3"},
      {[](calib::Predictions& q) { (*q.var)(199'999, 6) = std::nan(""); }, "predictions/var", 199'999, "positive finite"},
      {[](calib::Predictions& q) { (*q.density)(100'000) = 1.25; }, "predictions/density", 100'000, "[0, 1]"},
      {[](calib::Predictions& q) { (*q.z_dens)(3) = std::nan(""); }, "predictions/z_dens", 3, "must be finite"},
      {[](calib::Predictions& q) { q.box(120'000, 4) = -1.0; }, "predictions/box", 120'000, "column 4 (w)"},
  };
  for (const Bad& c : cases) {
    INFO(c.dataset << " row " << c.row);
    calib::Predictions q = p;
    c.edit(q);
    const auto serial = calib::FindPredictionViolation(q, 10, 0, RowPasses::kSerial);
    const auto parallel = calib::FindPredictionViolation(q, 10, 0, RowPasses::kParallel);
    REQUIRE(serial);
    REQUIRE(parallel);
    CHECK(serial->dataset == c.dataset);
    CHECK(serial->row == c.row);
    CHECK(serial->rule.find(c.rule) != std::string::npos);
    CHECK(parallel->dataset == serial->dataset);
    CHECK(parallel->row == serial->row);
    CHECK(parallel->rule == serial->rule);
  }
}

TEST_CASE("an HDF5 predictions file with a bad score, logit, var, density or z_dens is refused",
          "[match][bad-input]") {
  const fs::path dir = calib::test::TempDir("match_bad_values");
  const fs::path fixtures = calib::test::NuScenesFixtureDir();
  calib::RawDetections good =
      calib::io::ReadNuScenesJson(fixtures / "random_small.results.json", fixtures / "random_small.gt.json");
  const Eigen::Index n = good.predictions.size();
  good.predictions.logit = Eigen::ArrayXd::Zero(n);
  good.predictions.var = calib::BoxArray::Constant(n, calib::kBoxDims, 0.25);
  good.predictions.density = Eigen::ArrayXd::Constant(n, 0.5);
  good.predictions.z_dens = Eigen::ArrayXd::Zero(n);
  const fs::path out = dir / "out.h5";
  // Sets one value of /predictions/<name> (row, column) in a copy of the good file.
  const auto with = [&](const std::string& name, hsize_t row, hsize_t col, double value) {
    const fs::path p = dir / (name + ".h5");
    calib::io::WritePredictionsFile(p, good);
    H5::H5File f(p.string(), H5F_ACC_RDWR);
    H5::DataSet ds = f.openGroup("predictions").openDataSet(name);
    H5::DataSpace space = ds.getSpace();
    const int rank = space.getSimpleExtentNdims();
    const hsize_t start[2] = {row, col}, count[2] = {1, 1};
    space.selectHyperslab(H5S_SELECT_SET, count, start);
    H5::DataSpace one(rank, count);
    ds.write(&value, H5::PredType::NATIVE_DOUBLE, one, space);
    return p;
  };
  REQUIRE(calib::test::RunCalib("match --pred '" + with("score", 0, 0, 0.5).string() + "' --out '" + out.string() + "'")
              .exit_status == 0);
  fs::remove(out);
  ExpectRefusedHdf5(with("score", 11, 0, 1.5), out, {"'/predictions/score', row 11", "must lie in [0, 1]"});
  ExpectRefusedHdf5(with("logit", 12, 0, std::numeric_limits<double>::infinity()), out,
                    {"'/predictions/logit', row 12", "must be finite"});
  ExpectRefusedHdf5(with("var", 13, 2, -1.0), out, {"'/predictions/var', row 13", "column 2", "positive finite"});
  ExpectRefusedHdf5(with("density", 14, 0, -0.5), out, {"'/predictions/density', row 14", "[0, 1]"});
  ExpectRefusedHdf5(with("z_dens", 15, 0, std::nan("")), out, {"'/predictions/z_dens', row 15", "must be finite"});
}
