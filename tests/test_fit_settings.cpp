// The fit settings' table (fitters/fit_settings.hpp): its ranges are the
// documented ones (docs/choices.md, "Flags and fingerprints") and the ones
// the options' IsValid checks; every setting a fit does not use is refused
// with its reason, spelt as a flag or as a keyword; and the sweep's
// fingerprint changes exactly when a setting the fit uses changes.
#include <catch2/catch.hpp>
#include <limits>
#include <string>

#include "calib/error.hpp"
#include "calib/fitters/fit_request.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "commands/sweep_fingerprint.hpp"

using namespace calib;

namespace {

// The usage message of a request, or "" when it is accepted.
std::string Refusal(const FitSettingInputs& in, Spelling spelling = Spelling::kFlag) {
  try {
    MakeFitRequest(in, spelling);
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kUsage);
    return e.what();
  }
  return "";
}

struct Range {
  const char* name;
  const char* text;  // as docs/choices.md states it
  const char* inside_lo;
  const char* inside_hi;
  const char* outside_lo;
  const char* outside_hi;
  const char* context;  // a method that uses it: "cls TS", "cls HB", ...
};

// The documented ranges (docs/choices.md), with the values just inside and
// just outside each end worked out by hand.
const Range kRanges[] = {
    {"gamma", "[0, 1)", "0", "0.999999", "-0.1", "1", "cls DA-TS"},
    {"calib-fraction", "(0, 1)", "1e-9", "0.999999", "0", "1", "cls TS"},
    {"de-recombination", "[0, 1]", "0", "1", "-0.1", "1.0000001", "cls TS"},
    {"de-tol", "[0, inf)", "0", "1e300", "-1e-300", "1e999", "cls TS"},
    {"de-atol", "[0, inf)", "0", "1e300", "-1", "inf", "cls TS"},
    {"de-popsize", "[1, 10000]", "1", "10000", "0", "10001", "cls TS"},
    {"hb-bins", "[1, 10000]", "1", "10000", "0", "10001", "cls HB"},
    {"de-maxiter", "[1, 1000000]", "1", "1000000", "0", "1000001", "cls TS"},
    {"nlopt-maxeval", "[1, 100000000]", "1", "100000000", "0", "100000001", "cls TS nlopt"},
    {"min-class-samples", "[1, 1000000000]", "1", "1000000000", "0", "1000000001", "cls TS classwise"},
    {"threads", "[0, 1024]", "0", "1024", "-1", "1025", "cls TS"},
    {"seed", "[0, 18446744073709551615]", "0", "18446744073709551615", "-1", "18446744073709551616", "cls TS"},
};

FitSettingInputs InContext(const char* context) {
  const std::string c(context);
  FitSettingInputs in;
  in.Give("task", SettingInput::Text(c.substr(0, 3)));
  const auto space = c.find(' ', 4);
  const std::string method = c.substr(4, space == std::string::npos ? std::string::npos : space - 4);
  in.Give("method", SettingInput::Text(method));
  in.Give("scope", SettingInput::Text(c.find("classwise") != std::string::npos ? "classwise" : "global"));
  // The route named in the context; DE where none is named (the DE
  // settings' own route) unless the method is fitted in closed form.
  if (c.find("nlopt") != std::string::npos) in.Give("fitter", SettingInput::Text("nlopt"));
  else if (c.find("auto") != std::string::npos) in.Give("fitter", SettingInput::Text("auto"));
  else if (method != "IR" && method != "HB") in.Give("fitter", SettingInput::Text("de"));
  return in;
}

}  // namespace

TEST_CASE("the table's ranges are the documented ones, inside accepted, outside refused", "[settings]") {
  for (const Range& r : kRanges) {
    DYNAMIC_SECTION(r.name) {
      CHECK(SettingRangeText(FitSettingNamed(r.name)) == r.text);
      for (const char* ok : {r.inside_lo, r.inside_hi}) {
        FitSettingInputs in = InContext(r.context);
        in.Give(r.name, SettingInput::Text(ok));
        INFO(r.name << " " << ok);
        CHECK(Refusal(in).empty());
      }
      const bool integer = FitSettingNamed(r.name).kind != SettingKind::kReal;
      for (const char* bad : {r.outside_lo, r.outside_hi}) {
        FitSettingInputs in = InContext(r.context);
        in.Give(r.name, SettingInput::Text(bad));
        CHECK(Refusal(in) == "--" + std::string(r.name) + ": '" + bad + "' must be " +
                                 (integer ? "an integer" : "a number") + " in " + r.text);
        CHECK(Refusal(in, Spelling::kKeyword).rfind(SettingLabel(r.name, Spelling::kKeyword) + ": '", 0) == 0);
      }
    }
  }
}

TEST_CASE("numbers that arrived as numbers get the text's refusal", "[settings]") {
  const FitSetting& popsize = FitSettingNamed("de-popsize");
  CHECK_THROWS_WITH(CheckedSetting(popsize, SettingInput::Integer("0"), Spelling::kKeyword),
                    "de_popsize: '0' must be an integer in [1, 10000]");
  // An integer beyond 64 bits keeps its digits.
  CHECK_THROWS_WITH(CheckedSetting(popsize, SettingInput::Integer("100000000000000000000000"), Spelling::kKeyword),
                    "de_popsize: '100000000000000000000000' must be an integer in [1, 10000]");
  CHECK(std::get<std::int64_t>(CheckedSetting(popsize, SettingInput::Integer("15"), Spelling::kKeyword)) == 15);
  const FitSetting& gamma = FitSettingNamed("gamma");
  CHECK_THROWS_WITH(CheckedSetting(gamma, SettingInput::Real(1.0, "1.0"), Spelling::kKeyword),
                    "gamma: '1.0' must be a number in [0, 1)");
  CHECK_THROWS_WITH(CheckedSetting(gamma, SettingInput::Real(std::numeric_limits<double>::quiet_NaN(), "nan"),
                                   Spelling::kKeyword),
                    "gamma: 'nan' must be a number in [0, 1)");
  // An int for a real: -1 has no minus in the range's syntax, but is a number.
  CHECK_THROWS_WITH(CheckedSetting(gamma, SettingInput::Integer("-1"), Spelling::kKeyword),
                    "gamma: '-1' must be a number in [0, 1)");
  CHECK(std::get<double>(CheckedSetting(gamma, SettingInput::Integer("0"), Spelling::kKeyword)) == 0.0);
  CHECK_THROWS_WITH(CheckedSetting(FitSettingNamed("seed"), SettingInput::Integer("-1"), Spelling::kKeyword),
                    "seed: '-1' must be an integer in [0, 18446744073709551615]");
}

TEST_CASE("IsValid checks the table's ranges", "[settings]") {
  std::string why;
  ClassificationFitOptions o;
  REQUIRE(o.IsValid(&why));
  o.hb_bins = 10001;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "hb_bins must lie in [1, 10000]");
  o = {};
  o.min_class_samples = 0;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "min_class_samples must lie in [1, 1000000000]");
  o = {};
  o.gamma = 1.0;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "gamma must lie in [0, 1) so that phi stays positive");
  o = {};
  o.de.maxiter = 1000001;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "maxiter must lie in [1, 1000000]");
  o = {};
  o.de.threads = 1025;
  CHECK_FALSE(o.IsValid(&why));
  o = {};
  o.de.mutation_lo = o.de.mutation_hi = 0.0;  // F = 0 never leaves the base vector
  CHECK_FALSE(o.IsValid(&why));
  o = {};
  o.nlopt.max_evaluations = 100000001;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "max_evaluations must lie in [1, 100000000]");
  RegressionFitOptions r;
  r.gamma = -0.5;
  CHECK_FALSE(r.IsValid(&why));
}

TEST_CASE("a setting the fit does not use is refused with its reason, flag or keyword", "[settings]") {
  struct Case {
    const char* context;
    const char* name;
    const char* value;
    const char* flag_message;
    const char* keyword_message;
  };
  const Case cases[] = {
      {"cls TS", "hb-bins", "20", "--hb-bins does not apply here: it sets HB, not TS",
       "hb_bins does not apply here: it sets HB, not TS"},
      {"cls TS", "gamma", "0.3", "--gamma does not apply here: TS does not use the density",
       "gamma does not apply here: TS does not use the density"},
      {"cls DA-IR", "gamma", "0.3", "--gamma does not apply here: DA-IR's isotonic map has no gain phi_gamma",
       "gamma does not apply here: DA-IR's isotonic map has no gain phi_gamma"},
      {"cls TS", "min-class-samples", "10", "--min-class-samples does not apply here: it sets --scope classwise",
       "min_class_samples does not apply here: it sets scope classwise"},
      {"cls TS nlopt", "de-popsize", "20",
       "--de-popsize does not apply here: it sets differential evolution (--fitter de)",
       "de_popsize does not apply here: it sets differential evolution (fitter de)"},
      {"cls TS auto", "de-popsize", "20",
       "--de-popsize does not apply here: it sets differential evolution (--fitter de)",
       "de_popsize does not apply here: it sets differential evolution (fitter de)"},
      {"cls DA-IR auto", "threads", "2", "--threads does not apply here: it sets differential evolution (--fitter de)",
       "threads does not apply here: it sets differential evolution (fitter de)"},
      {"cls TS", "nlopt-maxeval", "100", "--nlopt-maxeval does not apply here: it sets NLopt (--fitter nlopt)",
       "nlopt_maxeval does not apply here: it sets NLopt (fitter nlopt)"},
      {"cls IR", "fitter", "de", "--fitter does not apply here: IR is fitted in closed form; no fitter searches it",
       "fitter does not apply here: IR is fitted in closed form; no fitter searches it"},
      {"cls HB", "threads", "2", "--threads does not apply here: HB is fitted in closed form",
       "threads does not apply here: HB is fitted in closed form"},
      {"cls IR", "bounds", "T=1:2", "--bounds does not apply here: IR has no parameters to bound",
       "bounds does not apply here: IR has no parameters to bound"},
      {"reg TS", "bounds", "T=1:2",
       "--bounds does not apply here: it sets --task cls; regression bounds scale with the data",
       "bounds does not apply here: it sets task cls; regression bounds scale with the data"},
      {"cls TS", "mca-variant", "design", "--mca-variant does not apply here: it sets the MCA objective of --task reg",
       "mca_variant does not apply here: it sets the MCA objective of task reg"},
      {"cls TS", "da-ir-search", "full", "--da-ir-search does not apply here: it sets the search of DA-IR's feature, not TS",
       "da_ir_search does not apply here: it sets the search of DA-IR's feature, not TS"},
      {"reg DA-TS", "hb-bins", "20", "--hb-bins does not apply here: it sets HB of --task cls",
       "hb_bins does not apply here: it sets HB of task cls"},
  };
  for (const Case& c : cases) {
    FitSettingInputs in = InContext(c.context);
    in.Give(c.name, SettingInput::Text(c.value));
    INFO(c.context << " " << c.name);
    CHECK(Refusal(in) == c.flag_message);
    CHECK(Refusal(in, Spelling::kKeyword) == c.keyword_message);
  }
  // The same settings where they apply are accepted.
  for (auto [context, name, value] :
       {std::tuple{"cls HB", "hb-bins", "20"}, {"cls DA-TS", "gamma", "0.3"}, {"cls TS classwise", "min-class-samples", "10"},
        {"cls TS", "de-popsize", "20"}, {"cls TS nlopt", "nlopt-maxeval", "100"}, {"cls TS", "bounds", "T=1:2"},
        {"reg TS", "mca-variant", "design"}, {"cls DA-IR", "da-ir-search", "full"}}) {
    FitSettingInputs in = InContext(context);
    in.Give(name, SettingInput::Text(value));
    INFO(context << " " << name);
    CHECK(Refusal(in).empty());
  }
}

TEST_CASE("the fingerprint changes exactly when a setting the fit uses changes", "[settings][sweep]") {
  // A valid value other than the default, per setting (worked out by hand).
  const std::pair<const char*, const char*> changes[] = {
      {"thresholds", "0.3"},      {"gamma", "0.35"},         {"calib-fraction", "0.5"},
      {"seed", "3"},              {"min-class-samples", "7"}, {"hb-bins", "9"},
      {"de-strategy", "rand1bin"}, {"de-popsize", "6"},       {"de-mutation", "0.6"},
      {"de-recombination", "0.9"}, {"de-tol", "0.02"},        {"de-atol", "0.001"},
      {"de-maxiter", "50"},       {"de-init", "sobol"},       {"de-updating", "deferred"},
      {"de-polish", "none"},      {"nlopt-algorithm", "GN_ISRES"}, {"nlopt-maxeval", "300"},
      {"da-ir-search", "full"},   {"threads", "2"},           {"mca-variant", "uncertainty-toolbox"}};
  const char* contexts[] = {"cls TS", "cls TS nlopt", "cls DA-TS classwise", "cls HB", "cls IR classwise",
                            "cls DA-IR", "cls DA-IR nlopt", "cls Beta", "reg TS", "reg DA-TS nlopt", "reg Depth classwise",
                            "cls TS auto", "cls DA-PS classwise auto", "cls DA-IR auto", "reg DA-TS auto"};
  auto fingerprint = [](const FitSettingInputs& in) {
    const FitRequest r = MakeFitRequest(in, Spelling::kFlag, UnusedSettings::kIgnore);
    const app::FitData data{"sha", r.calib_fraction};
    return r.task == Task::kClassification ? app::FitFingerprint(r.classification, data)
                                           : app::FitFingerprint(r.regression, data);
  };
  for (const char* context : contexts) {
    const app::Fingerprint base = fingerprint(InContext(context));
    const FitRequest r = MakeFitRequest(InContext(context), Spelling::kFlag);
    const FitContext c = r.task == Task::kClassification ? ContextOf(r.classification) : ContextOf(r.regression);
    for (const auto& [name, value] : changes) {
      FitSettingInputs in = InContext(context);
      in.Give(name, SettingInput::Text(value));
      // The fraction is the data's (FitData), not a setting of the options.
      if (std::string(name) == "calib-fraction") continue;
      const bool affects = SettingAffects(name, c);
      INFO(context << " " << name << (affects ? " affects" : " does not affect"));
      // gamma and min_class_samples are recorded for every fit (the sweep
      // gives a density-free or global fit their defaults).
      const bool recorded_always = std::string(name) == "gamma" || std::string(name) == "min-class-samples";
      // auto searches a non-smooth map (DA-IR, MCA) with DE's default
      // settings, which its fingerprint records; every consumer refuses DE
      // settings under auto (checked above), so the ignoring path, which
      // would pass them on, never carries them there.
      const bool auto_de = c.fitter == Fitter::kAuto && std::string(name).rfind("de-", 0) == 0;
      if (auto_de) continue;
      if (affects || !recorded_always) CHECK((fingerprint(in) != base) == affects);
    }
  }
  // Threads never change a result: no fit's fingerprint holds them.
  CHECK_FALSE(SettingAffects("threads", FitContext{}));
}
