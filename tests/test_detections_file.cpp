// The detections file: a round trip, the readers' tolerance of what h5py and
// other writers produce, and one rejection per validation rule of DESIGN
// section 3 (exit status 3, a message naming file, dataset, row and rule).
#include <H5Cpp.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <functional>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "support.hpp"

using namespace calib;

namespace {

std::filesystem::path Write(const std::string& name, const Detections& d) {
  const auto path = test::TempDir("detections_file/" + name) / (name + ".h5");
  io::WriteDetections(path, d);
  return path;
}

// Reads `path` expecting rejection; returns the message.
std::string Rejection(const std::filesystem::path& path) {
  try {
    io::ReadDetections(path);
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    CHECK(e.exit_status() == 3);
    const std::string message = e.what();
    CHECK(message.find(path.string()) != std::string::npos);
    return message;
  }
  FAIL("accepted " << path);
  return {};
}

void ExpectRejected(const std::string& name, const std::function<void(Detections&)>& corrupt,
                    const std::string& dataset, const std::string& row,
                    const std::string& rule_words) {
  Detections d = test::SmallDetections();
  corrupt(d);
  const std::string message = Rejection(Write(name, d));
  INFO(message);
  CHECK(message.find("'/detections/" + dataset + "'") != std::string::npos);
  if (!row.empty()) CHECK(message.find("row " + row) != std::string::npos);
  CHECK(message.find(rule_words) != std::string::npos);
}

// Edits a written file with the raw HDF5 API.
void EditFile(const std::filesystem::path& path, const std::function<void(H5::H5File&)>& edit) {
  H5::H5File file(path.string(), H5F_ACC_RDWR);
  edit(file);
}

}  // namespace

TEST_CASE("a written file reads back identically", "[io]") {
  const Detections d = test::SmallDetections(20);
  const Detections r = io::ReadDetections(Write("roundtrip", d));
  CHECK(r.class_names == d.class_names);
  CHECK(r.split == "val");
  CHECK((r.sample == d.sample).all());
  CHECK((r.label == d.label).all());
  CHECK((r.logit == d.logit).all());
  CHECK((r.matched == d.matched).all());
  CHECK(((r.center_dist == d.center_dist) || (r.center_dist.isNaN() && d.center_dist.isNaN())).all());
  CHECK((*r.ego_dist == *d.ego_dist).all());
  CHECK((*r.var == *d.var).all());
  CHECK((*r.mean == *d.mean).all());
  CHECK(r.has_boxes());
  CHECK_FALSE(r.score_calibrated);
}

TEST_CASE("chunked reading gives the same arrays as one read", "[io]") {
  const Detections d = test::SmallDetections(37);
  const auto path = Write("chunks", d);
  io::ReadOptions tiny;
  tiny.chunk_rows = 5;
  const Detections a = io::ReadDetections(path, tiny);
  const Detections b = io::ReadDetections(path);
  CHECK((a.logit == b.logit).all());
  CHECK((*a.gt == *b.gt || (a.gt->isNaN() && b.gt->isNaN())).all());
  CHECK((a.label == b.label).all());
}

TEST_CASE("a read large enough to be copied back in many blocks gives every value", "[io]") {
  // The parent copies the child's result in blocks of 1 MiB of the arrays,
  // over the threads (io/src/detections_wire.cpp): 150,000 rows make the
  // boxes 8.4 MB each in double, so many blocks, and blocks of float32 widened
  // to double. Each value is compared with what was written (float32 files:
  // the float32 of it), with the guarded child and without.
  Detections d = test::SmallDetections(150000);
  const auto path = test::TempDir("detections_blocks") / "f32.h5";
  io::WriteOptions f32;
  f32.floats = io::FloatStorage::kFloat32;
  io::WriteDetections(path, d, f32);
  const auto narrow = [](double v) { return static_cast<double>(static_cast<float>(v)); };
  for (const auto preflight : {io::Preflight::kGuardedChild, io::Preflight::kNone}) {
    io::ReadOptions options;
    options.preflight = preflight;
    const Detections r = io::ReadDetections(path, options);
    REQUIRE(r.size() == d.size());
    CHECK((r.sample == d.sample).all());
    CHECK((r.label == d.label).all());
    CHECK((r.matched == d.matched).all());
    bool logit = true, mean = true, var = true, gt = true;
    for (Eigen::Index i = 0; i < d.size(); ++i) {
      logit = logit && r.logit(i) == narrow(d.logit(i));
      for (int k = 0; k < kBoxDims; ++k) {
        mean = mean && (*r.mean)(i, k) == narrow((*d.mean)(i, k));
        var = var && (*r.var)(i, k) == narrow((*d.var)(i, k));
        const double g = (*d.gt)(i, k);
        gt = gt && (std::isnan(g) ? std::isnan((*r.gt)(i, k)) : (*r.gt)(i, k) == narrow(g));
      }
    }
    CHECK(logit);
    CHECK(mean);
    CHECK(var);
    CHECK(gt);
  }
}

TEST_CASE("float32 storage reads back as the float32 values", "[io]") {
  const Detections d = test::SmallDetections(10);
  const auto path = test::TempDir("detections_f32") / "f32.h5";
  io::WriteOptions options;
  options.floats = io::FloatStorage::kFloat32;
  io::WriteDetections(path, d, options);
  const Detections r = io::ReadDetections(path);
  for (Eigen::Index i = 0; i < d.size(); ++i)
    CHECK(r.logit(i) == static_cast<double>(static_cast<float>(d.logit(i))));
}

TEST_CASE("float32 boxes kept as float32 hold the values the widened read holds", "[io]") {
  const Detections d = test::SmallDetections(40);
  const auto path = test::TempDir("detections_f32_boxes") / "f32.h5";
  io::WriteOptions options;
  options.floats = io::FloatStorage::kFloat32;
  options.chunk_rows = 16;  // several chunks, so the transposition crosses chunks
  io::WriteDetections(path, d, options);
  io::ReadOptions single;
  single.float32_boxes = true;
  single.chunk_rows = 7;
  const Detections wide = io::ReadDetections(path);
  const Detections r = io::ReadDetections(path, single);
  REQUIRE(r.f32.mean);
  REQUIRE(r.f32.var);
  REQUIRE(r.f32.gt);
  CHECK_FALSE(r.mean);
  CHECK_FALSE(r.has_boxes());
  CHECK(r.has_any_boxes());
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    for (int k = 0; k < kBoxDims; ++k) {
      // The float32 of what was written, widened exactly.
      const double mean = static_cast<float>((*d.mean)(i, k));
      CHECK(static_cast<double>((*r.f32.mean)(i, k)) == mean);
      CHECK((*wide.mean)(i, k) == mean);
      CHECK(static_cast<double>((*r.f32.var)(i, k)) == static_cast<float>((*d.var)(i, k)));
    }
  }
  // float64 files keep their boxes in double whatever the option says.
  const Detections from_double = io::ReadDetections(Write("f64_boxes", d), single);
  CHECK(from_double.has_boxes());
  CHECK_FALSE(from_double.f32.mean);
}

TEST_CASE("float32 boxes are checked like widened ones", "[io][reject]") {
  Detections d = test::SmallDetections();
  (*d.var)(6, 2) = 0.0;
  const auto path = test::TempDir("detections_f32_reject") / "bad.h5";
  io::WriteOptions options;
  options.floats = io::FloatStorage::kFloat32;
  io::WriteDetections(path, d, options);
  io::ReadOptions single;
  single.float32_boxes = true;
  try {
    io::ReadDetections(path, single);
    FAIL("accepted a zero variance");
  } catch (const Error& e) {
    const std::string message = e.what();
    CHECK(message.find("'/detections/var', row 6") != std::string::npos);
    CHECK(message.find("> 0") != std::string::npos);
  }
}

TEST_CASE("a read fills only the optional datasets asked for", "[io]") {
  Detections d = test::SmallDetections(12);
  (*d.var)(3, 1) = -1.0;  // broken, but not read below
  const auto path = Write("selected", d);
  io::ReadOptions options;
  options.datasets = io::OptionalDatasets::None();
  options.datasets.density = true;
  const Detections r = io::ReadDetections(path, options);
  CHECK(r.density);
  CHECK_FALSE(r.ego_dist);
  CHECK_FALSE(r.mean);
  CHECK_FALSE(r.var);
  CHECK_FALSE(r.gt);
  CHECK((r.logit == d.logit).all());
  CHECK((*r.density == *d.density).all());
  // Asked for, the broken dataset is refused as always.
  options.datasets.var = true;
  CHECK_THROWS_AS(io::ReadDetections(path, options), Error);
}

TEST_CASE("every read checks center_dist, whatever optional datasets it asks for", "[io]") {
  Detections d = test::SmallDetections(12);
  d.center_dist(4) = NAN;  // a matched row
  io::ReadOptions options;
  options.datasets = io::OptionalDatasets::None();
  CHECK_THROWS_WITH(io::ReadDetections(Write("no_center_dist_read", d), options),
                    Catch::Contains("center_dist") && Catch::Contains("row 4"));
}

TEST_CASE("fixed-length strings and narrow integers are accepted", "[io]") {
  const auto path = Write("fixed_strings", test::SmallDetections());
  EditFile(path, [](H5::H5File& f) {
    f.removeAttr("class_names");
    H5::StrType fixed(H5::PredType::C_S1, 12);
    const hsize_t dims[1] = {3};
    H5::Attribute a = f.createAttribute("class_names", fixed, H5::DataSpace(1, dims));
    const char names[3][12] = {"car", "truck", "pedestrian"};
    a.write(fixed, names);
    f.removeAttr("schema_version");
    H5::Attribute v = f.createAttribute("schema_version", H5::PredType::STD_U8LE,
                                        H5::DataSpace(H5S_SCALAR));
    const std::uint8_t one = 1;
    v.write(H5::PredType::NATIVE_UINT8, &one);
  });
  const Detections r = io::ReadDetections(path);
  CHECK(r.class_names == std::vector<std::string>{"car", "truck", "pedestrian"});
}

TEST_CASE("missing required datasets are rejected by name", "[io][reject]") {
  for (const char* name : {"sample", "label", "logit", "matched", "center_dist"}) {
    DYNAMIC_SECTION(name) {
      const auto path = Write(std::string("missing_") + name, test::SmallDetections());
      EditFile(path, [&](H5::H5File& f) { f.openGroup("detections").unlink(name); });
      const std::string message = Rejection(path);
      CHECK(message.find(std::string("'/detections/") + name + "'") != std::string::npos);
      CHECK(message.find("missing") != std::string::npos);
    }
  }
}

TEST_CASE("shape mismatches are rejected", "[io][reject]") {
  ExpectRejected("short_label", [](Detections& d) { d.label.conservativeResize(5); }, "label",
                 "", "must be [8]");
  ExpectRejected("short_var", [](Detections& d) { d.var->conservativeResize(3, kBoxDims); },
                 "var", "", "[8, 7]");
}

TEST_CASE("a read in two parts rejects the dataset a read in one would", "[io][reject]") {
  // With boxes asked for, a second guarded child reads var, gt and
  // var_calibrated while the first reads the rest (io/src/detections_file.cpp,
  // PartsOf). Of two faults, the one a single reader meets first is reported:
  // label's (first part) before var's (second), and mean's (first part, its
  // last dataset) before gt's; a fault in the second part alone is reported.
  ExpectRejected("label_and_var", [](Detections& d) {
    d.label.conservativeResize(5);
    d.var->conservativeResize(3, kBoxDims);
  }, "label", "", "must be [8]");
  ExpectRejected("mean_and_gt", [](Detections& d) {
    d.mean->conservativeResize(4, kBoxDims);
    d.gt->conservativeResize(3, kBoxDims);
  }, "mean", "", "[8, 7]");
  ExpectRejected("gt_only", [](Detections& d) { d.gt->conservativeResize(3, kBoxDims); }, "gt", "",
                 "[8, 7]");
  // The same file read in one part (no preflight) names the same datasets.
  Detections both = test::SmallDetections();
  both.label.conservativeResize(5);
  both.var->conservativeResize(3, kBoxDims);
  io::ReadOptions single;
  single.preflight = io::Preflight::kNone;
  try {
    io::ReadDetections(Write("label_and_var_single", both), single);
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("'/detections/label'") != std::string::npos);
  }
}

TEST_CASE("the first violating row is reported whichever block of rows holds it", "[io][reject]") {
  // Rows are checked in blocks of 65,536 in parallel (io/src/detections_file.cpp,
  // CheckRows): of violations in the second and third blocks, the lower row.
  // (Both rules are checked after the read; labels are checked as read.)
  Detections d = test::SmallDetections(150000);
  d.logit(100000) = std::nan("");
  (*d.ego_dist)(70000) = -1.0;
  const std::string both = Rejection(Write("rows_two_blocks", d));
  INFO(both);
  CHECK(both.find("'/detections/ego_dist'") != std::string::npos);
  CHECK(both.find("row 70000") != std::string::npos);
  (*d.ego_dist)(70000) = 1.0;
  const std::string later = Rejection(Write("rows_third_block", d));
  INFO(later);
  CHECK(later.find("'/detections/logit'") != std::string::npos);
  CHECK(later.find("row 100000") != std::string::npos);
}

TEST_CASE("every row rule is enforced with its row", "[io][reject]") {
  ExpectRejected("label_high", [](Detections& d) { d.label(3) = 3; }, "label", "3", "outside [0, 3)");
  ExpectRejected("label_negative", [](Detections& d) { d.label(2) = -1; }, "label", "2", "outside");
  ExpectRejected("logit_nan", [](Detections& d) { d.logit(4) = NAN; }, "logit", "4", "finite");
  ExpectRejected("logit_inf", [](Detections& d) { d.logit(1) = INFINITY; }, "logit", "1", "finite");
  ExpectRejected("matched_two", [](Detections& d) { d.matched(5) = 2; }, "matched", "5", "0 or 1");
  ExpectRejected("var_zero", [](Detections& d) { (*d.var)(6, 2) = 0.0; }, "var", "6", "> 0");
  ExpectRejected("var_negative", [](Detections& d) { (*d.var)(1, 0) = -1.0; }, "var", "1", "> 0");
  ExpectRejected("var_nan", [](Detections& d) { (*d.var)(7, 4) = NAN; }, "var", "7", "finite");
  ExpectRejected("kappa_zero", [](Detections& d) { (*d.var)(3, 6) = 0.0; }, "var", "3", "kappa");
  ExpectRejected("gt_nan_on_match", [](Detections& d) { (*d.gt)(2, 1) = NAN; }, "gt", "2",
                 "ground-truth");
  ExpectRejected("center_dist_nan_on_match", [](Detections& d) { d.center_dist(4) = NAN; },
                 "center_dist", "4", "centre distance");
  ExpectRejected("ego_negative", [](Detections& d) { (*d.ego_dist)(0) = -0.5; }, "ego_dist", "0",
                 ">= 0");
  ExpectRejected("ego_nan", [](Detections& d) { (*d.ego_dist)(6) = NAN; }, "ego_dist", "6",
                 "finite");
  ExpectRejected("density_high", [](Detections& d) { (*d.density)(5) = 1.5; }, "density", "5",
                 "[0, 1]");
  ExpectRejected("density_negative", [](Detections& d) { (*d.density)(2) = -0.01; }, "density",
                 "2", "[0, 1]");
  ExpectRejected("score_calibrated_high",
                 [](Detections& d) {
                   d.score_calibrated = Eigen::ArrayXd::Constant(d.size(), 0.5);
                   (*d.score_calibrated)(3) = 1.2;
                 },
                 "score_calibrated", "3", "[0, 1]");
}

TEST_CASE("an unmatched row may carry NaN ground truth and centre distance", "[io]") {
  Detections d = test::SmallDetections();
  REQUIRE(d.matched(1) == 0);
  REQUIRE(std::isnan(d.center_dist(1)));
  CHECK_NOTHROW(io::ReadDetections(Write("unmatched_nan", d)));
}

TEST_CASE("unknown schema and newer versions are rejected", "[io][reject]") {
  auto set_string = [](H5::H5File& f, const char* name, const char* value) {
    f.removeAttr(name);
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    H5::Attribute a = f.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
    a.write(type, std::string(value));
  };
  {
    const auto path = Write("wrong_schema", test::SmallDetections());
    EditFile(path, [&](H5::H5File& f) { set_string(f, "schema", "calib.artefact"); });
    const std::string message = Rejection(path);
    CHECK(message.find("root attribute 'schema'") != std::string::npos);
  }
  {
    const auto path = Write("newer_version", test::SmallDetections());
    EditFile(path, [](H5::H5File& f) {
      f.removeAttr("schema_version");
      H5::Attribute a = f.createAttribute("schema_version", H5::PredType::STD_I32LE,
                                          H5::DataSpace(H5S_SCALAR));
      const int two = 2;
      a.write(H5::PredType::NATIVE_INT, &two);
    });
    const std::string message = Rejection(path);
    CHECK(message.find("newer") != std::string::npos);
  }
  {
    const auto path = Write("no_schema", test::SmallDetections());
    EditFile(path, [](H5::H5File& f) { f.removeAttr("schema"); });
    CHECK(Rejection(path).find("'schema'") != std::string::npos);
  }
}

TEST_CASE("class names must be distinct UTF-8 text", "[io][reject]") {
  auto set_names = [](const std::filesystem::path& path, std::vector<std::string> names) {
    EditFile(path, [&](H5::H5File& f) {
      f.removeAttr("class_names");
      H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
      std::vector<const char*> ptrs;
      for (const auto& n : names) ptrs.push_back(n.c_str());
      const hsize_t dims[1] = {names.size()};
      H5::Attribute a = f.createAttribute("class_names", type, H5::DataSpace(1, dims));
      if (!names.empty()) a.write(type, ptrs.data());
    });
  };
  const auto latin1 = Write("latin1_names", test::SmallDetections());
  set_names(latin1, {"car", "caf\xe9", "pedestrian"});
  CHECK(Rejection(latin1).find("UTF-8") != std::string::npos);
  const auto dup = Write("duplicate_names", test::SmallDetections());
  set_names(dup, {"car", "truck", "car"});
  CHECK(Rejection(dup).find("distinct") != std::string::npos);
  const auto empty = Write("empty_names", test::SmallDetections());
  set_names(empty, {});
  CHECK(Rejection(empty).find("'class_names'") != std::string::npos);
  // A 3 x 1 array of the same three names is not a list of them.
  const auto two_d = Write("two_d_names", test::SmallDetections());
  EditFile(two_d, [](H5::H5File& f) {
    f.removeAttr("class_names");
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    const char* names[3] = {"car", "truck", "pedestrian"};
    const hsize_t dims[2] = {3, 1};
    H5::Attribute a = f.createAttribute("class_names", type, H5::DataSpace(2, dims));
    a.write(type, names);
  });
  CHECK(Rejection(two_d).find("root attribute 'class_names': has 2 dimensions; it must be a "
                              "one-dimensional array") != std::string::npos);
}

TEST_CASE("a group where a dataset belongs is rejected by name", "[io][reject]") {
  const auto path = Write("logit_group", test::SmallDetections());
  EditFile(path, [](H5::H5File& f) {
    H5::Group g = f.openGroup("detections");
    g.unlink("logit");
    g.createGroup("logit");
  });
  const std::string message = Rejection(path);
  CHECK(message.find("'/detections/logit'") != std::string::npos);
  CHECK(message.find("not a dataset") != std::string::npos);
}

TEST_CASE("a file that is not HDF5 is rejected, not crashed on", "[io][reject]") {
  const auto path = test::TempDir("detections_garbage") / "garbage.h5";
  { std::ofstream(path) << "not an hdf5 file"; }
  CHECK(Rejection(path).find("HDF5") != std::string::npos);
  CHECK(Rejection(path.parent_path() / "absent.h5").find("cannot open") != std::string::npos);
}

TEST_CASE("a failed write leaves no file behind", "[io]") {
  const auto dir = test::TempDir("detections_failed_write");
  const auto path = dir / "missing_folder" / "x.h5";
  CHECK_THROWS_AS(io::WriteDetections(path, test::SmallDetections()), Error);
  CHECK_FALSE(std::filesystem::exists(path));
  CHECK(std::filesystem::is_empty(dir));
}
