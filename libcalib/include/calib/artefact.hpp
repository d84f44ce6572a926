// A fitted calibrator over a threshold grid (DESIGN section 8): the data
// model is calib/definitions/artefact_model.hpp (shared with the runtime);
// here libcalib applies it to a split. io/ reads and writes it as JSON.
#pragma once

#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "calib/calibrators.hpp"
#include "calib/definitions/artefact_model.hpp"
#include "calib/density.hpp"
#include "calib/detections.hpp"

namespace calib {

// How a fitted map is applied to many rows. kDefault: a smooth confidence
// map and every variance map through the SIMD passes of the CPU's
// instruction set (within a few doubles of the scalar definitions; TS's and
// Depth's variance maps to the bit), tables row by row; CALIB_APPLY=scalar
// in the environment turns it into kScalar (CALIB_APPLY=simd or unset keeps
// it; any other value is refused with kUsage). kScalar: every map row by
// row with the scalar definitions and the standard library's exp and tanh,
// as the runtime and exported headers compute them (golden vectors).
enum class MapPath { kDefault, kScalar };

// Calibrated confidences of `rows` of `d` under the classification fit `f`:
// the class's parameter set (class-wise scope), the density standardised
// with the fit's statistics, or z_dens as is. Throws kInvalidData (naming
// `source`) when a density-aware artefact meets a file without density or
// z_dens, the class names differ from the artefact's, a label is not one of
// its classes, or a confidence comes out non-finite (row named).
Eigen::ArrayXd CalibratedConfidences(const Artefact& a, const ThresholdFit& f, const Detections& d,
                                     const std::vector<Eigen::Index>& rows,
                                     const std::string& source, MapPath path = MapPath::kDefault);

// Calibrated variances (kappa in column 6) of `rows` of `d` under the
// regression fit `f`. Throws kInvalidData (naming `source`) when the file
// lacks `var`, `ego_dist` (methods that use it) or density (density-aware
// methods), a label is not one of the artefact's classes, or an output
// comes out non-finite (row named).
BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const std::string& source,
                             MapPath path = MapPath::kDefault);
// The same with the uncalibrated variances of `rows` given, row j for
// rows[j] (an evaluation's own, gathered already), instead of read from `d`.
BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const BoxArray& var,
                             const std::string& source, MapPath path = MapPath::kDefault);

// What the last bits of `a`'s outputs under MapPath::kDefault depend on: the
// instruction set of the SIMD passes ("avx512", "avx2", "sse2", "generic"),
// or "scalar" under CALIB_APPLY=scalar; empty where they depend on neither
// (tables, TS's and Depth's variance maps). Evaluations record it.
std::string MapApplicationOf(const Artefact& a);
// The same for any artefact of `method` (it depends on the method alone).
std::string MapApplicationOf(const std::variant<ClsMethod, RegMethod>& method);

// Checks that the artefact was fitted for the classes of `d`.
void CheckSameClasses(const Artefact& a, const Detections& d, const std::string& source);

// Checks what applying the fit `f` of `a` to `d` needs besides the inputs of
// the map's first argument (the logit, the variances): the same classes, the
// density (or z_dens) of a density-aware method, the ego distance of a
// method that uses it. Throws kInvalidData naming `source`.
// CalibratedConfidences and CalibratedVariances run it themselves.
void CheckArtefactInputs(const Artefact& a, const ThresholdFit& f, const Detections& d,
                         const std::string& source);

}  // namespace calib
