# Curve fitting: Ceres (Levenberg-Marquardt, covariance), NLopt (global start search),
# Eigen (least squares). None of them appears in the public headers under include/.
find_package(Ceres REQUIRED)
if(TRACTION_STATIC_TOOL)
  include(${PROJECT_SOURCE_DIR}/cmake/tractionStaticLink.cmake)
  # Debian ships no libunwind.a fit for a position-independent executable, and of METIS
  # only the versioned shared library.
  traction_static_link_alternative(Ceres::ceres
    ARCHIVES glog gflags spqr cholmod amd camd ccolamd colamd suitesparseconfig cxsparse
             lapack f77blas blas atlas gfortran quadmath gomp
    SHARED unwind libmetis.so.5)
endif()
find_package(NLopt REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
# Boost.Math (header-only): Student's t quantiles of the confidence intervals.
find_package(Boost REQUIRED)
# std::thread: the thread pool of the independent fits (--jobs).
find_package(Threads REQUIRED)

add_library(traction_fit STATIC
  src/curve_fit.cc
  src/curve_polish.cc
  src/rate_grid.cc
  src/rate_refinement.cc
  src/regression.cc
  src/family_fit.cc
  src/constrained_family.cc
  src/maximize.cc
  src/field_fit.cc
  src/normal_equations.cc
  src/parameter_covariance.cc
  src/thread_pool.cc)
add_library(traction::fit ALIAS traction_fit)
set_target_properties(traction_fit PROPERTIES EXPORT_NAME fit)
target_include_directories(traction_fit PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(traction_fit
  PUBLIC traction_runtime
  PRIVATE Threads::Threads Ceres::ceres NLopt::nlopt Eigen3::Eigen fmt::fmt $<BUILD_INTERFACE:Boost::headers>
          $<BUILD_INTERFACE:traction_warnings>)
if(TRACTION_INSTALL)
  install(TARGETS traction_fit EXPORT tractionFitTargets)
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endif()
