# Loss functions over a data slice (NLL, Brier, MCA, Gaussian NLL) for the
# calibrators' fits. The parametric objectives arrive with the classification
# and regression calibrators; the target exists now so that the dependency
# direction apps -> fitters -> objectives -> libcalib is fixed from the start.
add_library(calib_objectives INTERFACE)
add_library(calib::objectives ALIAS calib_objectives)
target_link_libraries(calib_objectives INTERFACE calib::core)
