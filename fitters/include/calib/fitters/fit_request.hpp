// A fit as asked for by its settings (fit_settings.hpp), checked and turned
// into the typed options of its task: the one builder `calib fit`, `calib
// sweep` and Python's calib.fit and estimators share.
#pragma once

#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "calib/split.hpp"

namespace calib {

// What a fit is asked for, checked: the typed options of its task (the
// other task's are left default), and the part of the file it fits on.
struct FitRequest {
  Task task = Task::kClassification;
  ClassificationFitOptions classification;
  RegressionFitOptions regression;
  Part part = Part::kCalib;
  double calib_fraction = 0.4;
};

// kRefuse: a setting given that the fit does not use is a usage Error
// ("LABEL does not apply here: REASON"), as `calib fit` and Python refuse
// it; kIgnore: it is not refused, and its value reaches the options' member
// (which the fit does not read), as the sweep, which gives one route and
// one gamma to every method, needs.
enum class UnusedSettings { kRefuse, kIgnore };

// Checks every setting given (syntax and range, in table order), then the
// target (task, method, scope, fitter, objective), then that every setting
// given applies, then the names and texts, and returns the validated options
// (IsValid). Every failure is a usage Error naming the setting as `spelling`
// spells it.
FitRequest MakeFitRequest(const FitSettingInputs& given, Spelling spelling,
                          UnusedSettings unused = UnusedSettings::kRefuse);

}  // namespace calib
