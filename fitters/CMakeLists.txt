# Differential evolution (our own), NLopt global search and Ceres local
# refinement. Filled in with the calibrators' fits; see objectives/.
add_library(calib_fitters INTERFACE)
add_library(calib::fitters ALIAS calib_fitters)
target_link_libraries(calib_fitters INTERFACE calib::objectives)
