// Every flag rule of issue 12 item 3 (and the outputs-over-inputs rule of
// item 2): each hostile command line exits 2 with a message that names the
// flag and states what it accepts. The data file is absent unless a rule
// needs one, so a missing check would show as exit 3, not pass.
#include <catch2/catch.hpp>
#include <filesystem>

#include "calib/fitters/differential_evolution.hpp"
#include "calib/io/sha256.hpp"
#include "support.hpp"

using calib::test::RunCalib;
namespace fs = std::filesystem;

namespace {

// Runs `args`; checks exit 2 and that each fragment is in the message.
void Usage(const std::string& args, std::initializer_list<const char*> fragments) {
  const auto r = RunCalib(args);
  INFO("calib " << args << "\n" << r.output);
  CHECK(r.exit_status == 2);
  for (const char* fragment : fragments) CHECK(r.output.find(fragment) != std::string::npos);
}

const std::string kFit = "fit --data absent.h5 --out never.json --task cls --method TS --scope global ";
const std::string kFitReg = "fit --data absent.h5 --out never.json --task reg --method TS --scope global ";
const std::string kSweep = "sweep --data absent.h5 --out never-sweep ";
const std::string kEvaluate = "evaluate --data absent.h5 ";

}  // namespace

TEST_CASE("fractions lie in (0, 1), both ends open", "[cli][flags]") {
  for (const char* bad : {"nan", "2", "-1", "0", "1", "inf", "0.4x"})
    Usage(kSweep + "--calib-fraction '" + bad + "'", {"--calib-fraction", "in (0, 1)"});
  Usage(kSweep + "--calib-fraction ''", {"--calib-fraction has an empty value"});
  Usage(kFit + "--calib-fraction 0", {"--calib-fraction", "in (0, 1)"});
  Usage(kEvaluate + "--calib-fraction 1", {"--calib-fraction", "in (0, 1)"});
}

TEST_CASE("the crossover probability lies in [0, 1], both ends closed as in scipy", "[cli][flags]") {
  for (const char* bad : {"1.5", "-0.1", "nan"})
    Usage(kFit + "--de-recombination " + bad, {"--de-recombination", "in [0, 1]"});
}

TEST_CASE("gamma lies in [0, 1)", "[cli][flags]") {
  Usage("fit --data absent.h5 --out never.json --task cls --method DA-TS --scope global --gamma 1",
        {"--gamma", "in [0, 1)"});
  Usage(kSweep + "--methods cls:DA-TS --gamma 0.1,1.5", {"--gamma", "in [0, 1)"});
  Usage(kSweep + "--methods cls:DA-TS --gamma -0.1", {"--gamma", "in [0, 1)"});
}

TEST_CASE("a threshold to apply or export lies in [0, 1]", "[cli][flags]") {
  Usage("apply --data absent.h5 --artefact a.json --out o.h5 --threshold 2", {"--threshold", "in [0, 1]"});
  Usage("export --artefact a.json --format json --out o.json --threshold -1", {"--threshold", "in [0, 1]"});
  Usage("apply --data absent.h5 --artefact a.json --out o.h5 --threshold nan", {"--threshold", "in [0, 1]"});
}

TEST_CASE("counts are positive integers with an upper bound", "[cli][flags]") {
  for (const char* bad : {"1000000000", "0", "-3", "1.5", "15x"})
    Usage(kFit + "--de-popsize " + bad, {"--de-popsize", "in [1, 10000]"});
  Usage("fit --data absent.h5 --out never.json --task cls --method HB --scope global --hb-bins 2000000000",
        {"--hb-bins", "in [1, 10000]"});
  Usage("fit --data absent.h5 --out never.json --task cls --method HB --scope global --hb-bins 0",
        {"--hb-bins", "in [1, 10000]"});
  Usage(kFit + "--de-maxiter 0", {"--de-maxiter", "in [1, 1000000]"});
  Usage(kFit + "--fitter nlopt --nlopt-maxeval -1", {"--nlopt-maxeval", "in [1, 100000000]"});
  Usage(kFit + "--fitter nlopt --nlopt-maxeval 0", {"--nlopt-maxeval", "in [1, 100000000]"});
  Usage("fit --data absent.h5 --out never.json --task cls --method TS --scope classwise --min-class-samples 0",
        {"--min-class-samples", "in [1, 1000000000]"});
  Usage(kFit + "--threads -1", {"--threads", "in [0, 1024]"});
  Usage(kSweep + "--jobs 0", {"--jobs", "in [1, 1024]"});
  Usage("synth --out never-synth --samples 0", {"--samples", "in [1, 10000000]"});
  Usage("synth --out never-synth --shift-samples 20000000", {"--shift-samples", "in [1, 10000000]"});
  Usage("synth --out never-synth --candidates 0", {"--candidates", "in (0, 300]"});
}

TEST_CASE("DE options refuse a population that would overflow", "[cli][flags][de]") {
  calib::DeOptions de;
  de.popsize = 1000000000;
  std::string why;
  CHECK_FALSE(de.IsValid(&why));
  CHECK(why.find("popsize must lie in [1, 10000]") != std::string::npos);
  de.popsize = calib::DeOptions::kMaxPopsize;
  CHECK(de.IsValid(&why));
  de.tol = std::numeric_limits<double>::infinity();
  CHECK_FALSE(de.IsValid(&why));
  CHECK(why.find("finite") != std::string::npos);
}

TEST_CASE("seeds are unsigned 64-bit integers", "[cli][flags]") {
  Usage(kFit + "--seed 18446744073709551616", {"--seed", "in [0, 18446744073709551615]"});
  Usage("synth --out never-synth --seed -1", {"--seed", "in [0, 18446744073709551615]"});
  Usage(kSweep + "--seed 1e3", {"--seed", "in [0, 18446744073709551615]"});
  // The largest one is accepted.
  const auto dir = calib::test::TempDir("flags_seed_max");
  CHECK(RunCalib("synth --out '" + dir.string() + "' --samples 5 --no-shift --seed 18446744073709551615")
            .exit_status == 0);
}

TEST_CASE("tolerances are finite and non-negative", "[cli][flags]") {
  for (const char* bad : {"inf", "-1", "nan", "1e999"}) {
    Usage(kFit + "--de-tol " + bad, {"--de-tol", "in [0, inf)"});
    Usage(kFit + "--de-atol " + bad, {"--de-atol", "in [0, inf)"});
  }
}

TEST_CASE("mutation is F in (0, 2] or lo,hi with 0 <= lo < hi <= 2", "[cli][flags]") {
  Usage(kFit + "--de-mutation 2,1", {"--de-mutation", "lo < hi"});
  Usage(kFit + "--de-mutation 0.5,0.4", {"--de-mutation", "lo < hi"});
  Usage(kFit + "--de-mutation 0.5,0.5", {"--de-mutation", "lo < hi"});
  Usage(kFit + "--de-mutation 3", {"--de-mutation", "(0, 2]"});
  Usage(kFit + "--de-mutation 0", {"--de-mutation", "(0, 2]"});
  Usage(kFit + "--de-mutation 0.5,2.5", {"--de-mutation", "0 <= lo < hi <= 2"});
  Usage(kFit + "--de-mutation 0.5,", {"--de-mutation", "0 <= lo < hi <= 2"});
}

TEST_CASE("grids: ranges non-empty and increasing, lists strictly increasing", "[cli][flags]") {
  Usage(kFit + "--thresholds 0.3:0.3:0.1", {"--thresholds", "start < stop"});
  Usage(kFit + "--thresholds 0.5:0.1:0.1", {"--thresholds", "start < stop"});
  Usage(kSweep + "--thresholds 0.1:0.5:0", {"--thresholds", "step > 0"});
  Usage(kEvaluate + "--thresholds 0.3,0.1", {"--thresholds", "strictly increasing"});
  Usage(kEvaluate + "--thresholds 0.3,0.3", {"--thresholds", "strictly increasing"});
  Usage(kEvaluate + "--thresholds 0:1:1e-9", {"--thresholds", "more than 100000 points"});
}

TEST_CASE("lists have no empty item", "[cli][flags]") {
  Usage(kSweep + "--methods ''", {"--methods has an empty value"});
  Usage(kSweep + "--methods cls:TS,,", {"--methods", "empty item"});
  Usage(kSweep + "--scopes ''", {"--scopes has an empty value"});
  Usage(kSweep + "--methods cls:DA-TS --gamma 0.1,,0.2", {"--gamma", "empty item"});
  Usage(kFit + "--bounds T=1:2,", {"--bounds", "empty item"});
  Usage(kFit + "--thresholds 0.1,,0.3", {"--thresholds", "is not a plain decimal number"});
}

// Numbers are plain decimal everywhere (no hexadecimal, no sign where none is
// meaningful, no spaces), empty values and repeated switches are refused, and
// a flag the method does not use is a usage error (issue 31).
TEST_CASE("numbers are plain decimal; empty values, repeats and unused flags are refused", "[cli][flags]") {
  for (const char* bad : {"0x1p-2", "'0.3 '", "' 0.3'", "+0.3", "-0.3", "0.3e", "1e", ".", "inf", "nan", "'0,3 '"}) {
    Usage(kFit + "--thresholds " + bad, {"--thresholds", "is not a plain decimal number"});
    Usage(kEvaluate + "--thresholds " + std::string(bad), {"--thresholds", "is not a plain decimal number"});
  }
  Usage(kFit + "--calib-fraction 0x1p-2", {"--calib-fraction", "must be a number in (0, 1)"});
  Usage(kFit + "--calib-fraction +0.5", {"--calib-fraction", "must be a number in (0, 1)"});
  Usage(kFit + "--de-tol ' 0.1'", {"--de-tol", "must be a number in [0, inf)"});
  Usage(kFit + "--de-popsize +20", {"--de-popsize", "must be an integer in [1, "});
  Usage(kFit + "--de-popsize -0", {"--de-popsize", "must be an integer in [1, "});
  Usage(kFit + "--bounds ''", {"--bounds has an empty value"});
  Usage(kFit + "--seed ''", {"--seed has an empty value"});
  Usage(kFit + "--quiet --quiet", {"--quiet is given 2 times; give it once"});
  Usage(kFit + "--seed 1 --seed 2", {"--seed", "At Most 1"});
  const std::string fit = "fit --data absent.h5 --out never.json --task cls --scope global ";
  Usage(fit + "--method IR --fitter nlopt", {"--fitter does not apply here: IR is fitted in closed form"});
  Usage(fit + "--method HB --fitter de", {"--fitter does not apply here: HB is fitted in closed form"});
  Usage(fit + "--method DA-IR --gamma 0.3", {"--gamma does not apply here: DA-IR's isotonic map has no gain"});
}

TEST_CASE("shards are K/N with 1 <= K <= N and nothing trailing", "[cli][flags]") {
  for (const char* bad : {"1/2/3", "2/2x", "0/2", "3/2", "/2", "1/", "1", "-1/2", "1/0"})
    Usage(kSweep + "--shard '" + bad + "'", {"--shard", "1 <= K <= N"});
}

TEST_CASE("unknown names are refused with the accepted ones", "[cli][flags]") {
  Usage(kFitReg + "--mca-variant bogus", {"--mca-variant", "design, uncertainty-toolbox"});
  // Every value is checked before whether the fit uses it (fit_request.hpp).
  Usage(kFit + "--mca-variant bogus", {"--mca-variant", "design, uncertainty-toolbox"});
  Usage(kFit + "--mca-variant design", {"--mca-variant", "does not apply"});
  Usage(kEvaluate + "--mca-variant bogus", {"--mca-variant", "design, uncertainty-toolbox"});
  Usage(kFit + "--de-strategy best9bin", {"--de-strategy", "best1bin"});
  Usage(kFit + "--de-init grid", {"--de-init", "latinhypercube, sobol, random"});
  Usage(kFit + "--de-updating later", {"--de-updating", "immediate, deferred"});
  Usage(kFit + "--fitter nlopt --nlopt-algorithm LN_FOO", {"--nlopt-algorithm", "GN_CRS2_LM"});
  Usage(kFit + "--fitter adam", {"--fitter", "de, nlopt, ceres"});
  Usage(kSweep + "--fitter adam", {"--fitter", "de, nlopt, ceres"});
  Usage(kFit + "--objective hinge", {"--objective", "nll, brier"});
  Usage(kFitReg + "--objective hinge", {"--objective", "mca, gaussian-nll"});
  Usage(kFit + "--de-polish lbfgs", {"--de-polish", "ceres or none"});
  Usage(kFit + "--da-ir-search full", {"--da-ir-search", "does not apply", "not TS"});
  Usage(kFitReg + "--da-ir-search full", {"--da-ir-search", "does not apply"});
  Usage("fit --data absent.h5 --out never.json --task cls --method DA-IR --scope global --da-ir-search sideways",
        {"--da-ir-search", "angle or full"});
  Usage("fit --data absent.h5 --out never.json --task cls --method XS --scope global", {"--method", "DA-IR"});
  Usage("fit --data absent.h5 --out never.json --task cls --method TS --scope sideways", {"--scope", "global"});
  Usage(kSweep + "--scopes global,sideways", {"--scopes", "global, classwise"});
  Usage(kSweep + "--methods cls:XS", {"--methods", "cls:NAME"});
  Usage(kEvaluate + "--part middle", {"--part", "calib, test or all"});
}

TEST_CASE("duplicate keys and items are refused", "[cli][flags]") {
  Usage(kFit + "--bounds T=1:2,T=3:4", {"--bounds", "bounded twice"});
  Usage(kFit + "--bounds a=1:2,a=3:4", {"--bounds", "'a' is bounded twice"});
  Usage(kSweep + "--methods cls:TS,cls:TS", {"--methods", "listed twice"});
  Usage(kSweep + "--methods cls:TS,cls:ts", {"--methods", "listed twice"});
  Usage(kSweep + "--scopes global,global", {"--scopes", "listed twice"});
  Usage(kSweep + "--methods cls:DA-TS --gamma 0.1,0.1", {"--gamma", "listed twice"});
  Usage(kSweep + "--methods cls:DA-TS --gamma 0.1,0.10000000001", {"--gamma", "listed twice"});
}

TEST_CASE("bounds are name=lo:hi with finite lo < hi", "[cli][flags]") {
  Usage(kFit + "--bounds T=2:1", {"--bounds", "lo < hi"});
  Usage(kFit + "--bounds T=a:b", {"--bounds", "two finite numbers"});
  Usage(kFit + "--bounds T=1:inf", {"--bounds", "two finite numbers"});
  Usage(kFit + "--bounds T", {"--bounds", "name=lo:hi"});
  Usage(kFit + "--bounds =1:2", {"--bounds", "name=lo:hi"});
}

TEST_CASE("a flag the task, method, scope or fitter does not use says so", "[cli][flags]") {
  Usage(kFit + "--hb-bins 20", {"--hb-bins", "does not apply", "HB"});
  Usage(kFit + "--mca-variant design", {"--mca-variant", "does not apply"});
  Usage(kFit + "--gamma 0.3", {"--gamma", "does not apply", "density"});
  Usage(kFitReg + "--gamma 0.3", {"--gamma", "does not apply", "density"});
  Usage(kFit + "--min-class-samples 10", {"--min-class-samples", "does not apply", "classwise"});
  Usage(kFit + "--fitter nlopt --de-popsize 20", {"--de-popsize", "does not apply", "--fitter de"});
  Usage(kFit + "--fitter ceres --threads 2", {"--threads", "does not apply", "--fitter de"});
  Usage(kFit + "--nlopt-maxeval 100", {"--nlopt-maxeval", "does not apply", "--fitter nlopt"});
  Usage("fit --data absent.h5 --out never.json --task cls --method IR --scope global --de-popsize 20",
        {"--de-popsize", "does not apply", "closed form"});
  Usage("fit --data absent.h5 --out never.json --task cls --method IR --scope global --bounds T=1:2",
        {"--bounds", "does not apply", "no parameters"});
  Usage(kFitReg + "--objective gaussian-nll --fitter ceres --mca-variant design",
        {"--mca-variant", "does not apply", "--objective mca"});
  Usage(kFitReg + "--hb-bins 20", {"--hb-bins", "does not apply"});
  Usage(kFitReg + "--bounds T=1:2", {"--bounds", "--task cls"});
  Usage(kSweep + "--methods cls:TS,reg:TS --gamma 0.1", {"--gamma", "does not apply", "density"});
  Usage(kEvaluate + "--no-curves", {"--no-curves", "does not apply", "--json"});
}

TEST_CASE("no command writes over one of its inputs", "[cli][flags]") {
  const auto dir = calib::test::TempDir("flags_overwrite");
  REQUIRE(RunCalib("synth --out '" + dir.string() + "' --samples 60 --no-shift --seed 4").exit_status == 0);
  const std::string val = (dir / "val.h5").string();
  // The same file spelt another way: equivalence, not string comparison.
  const std::string val_again = (dir / "." / ".." / dir.filename() / "val.h5").string();
  const std::string before = calib::io::Sha256OfFile(val);
  const std::string art = (dir / "ts.json").string();
  REQUIRE(RunCalib("fit --data '" + val + "' --task cls --method TS --scope global --thresholds 0.3 --fitter ceres --quiet --out '" + art + "'").exit_status == 0);
  const std::string art_before = calib::io::Sha256OfFile(art);
  Usage("fit --data '" + val + "' --task cls --method TS --scope global --thresholds 0.3 --out '" + val_again + "'",
        {"--out", "--data", "same file"});
  Usage("evaluate --data '" + val + "' --json '" + val_again + "'", {"--json", "--data", "same file"});
  Usage("evaluate --data '" + val + "' --artefact '" + art + "' --json '" + art + "'",
        {"--json", "--artefact", "same file"});
  Usage("apply --data '" + val + "' --artefact '" + art + "' --threshold 0.3 --out '" + art + "'",
        {"--out", "--artefact", "same file"});
  Usage("export --artefact '" + art + "' --format json --out '" + art + "'", {"--out", "--artefact", "same file"});
  Usage("sweep --data '" + val + "' --out '" + val_again + "' --methods cls:TS --thresholds 0.3",
        {"--out", "--data", "same file"});
  // Two shifted files with one split name would write the same metrics.
  fs::create_directories(dir / "other");
  fs::copy_file(val, dir / "other" / "val.h5");
  Usage("sweep --data '" + val + "' --shift '" + val + "' --shift '" + (dir / "other" / "val.h5").string() +
            "' --out '" + (dir / "sweep").string() + "' --methods cls:TS --thresholds 0.3",
        {"--shift", "split name 'val'"});
  CHECK(calib::io::Sha256OfFile(val) == before);
  CHECK(calib::io::Sha256OfFile(art) == art_before);
  CHECK_FALSE(fs::exists(dir / "sweep"));
  // apply's documented in-place update: --out equal to --data keeps the file
  // valid and adds the calibrated confidences.
  const auto in_place = RunCalib("apply --data '" + val + "' --artefact '" + art + "' --threshold 0.3 --out '" + val + "'");
  INFO(in_place.output);
  CHECK(in_place.exit_status == 0);
  const auto check = RunCalib("validate '" + val + "'");
  CHECK(check.exit_status == 0);
  CHECK(check.output.find("score_calibrated") != std::string::npos);
}
