// The estimators the registry lists (src/estimators.cpp), one file each.
#pragma once

#include "calib/density/estimator.hpp"

namespace calib::density {

const EstimatorDefinition& GdaEstimator();   // src/gda_estimator.cpp
const EstimatorDefinition& GmmEstimator();   // src/gmm_estimator.cpp
const EstimatorDefinition& FlowEstimator();  // src/flow_estimator.cpp

}  // namespace calib::density
