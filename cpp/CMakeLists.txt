# Stages in data-flow order; a stage may only depend on stages listed before it.
set(PTM_STAGES geometry sim extract reconstruct label skeleton calib hw stream camera studio)
# Developer builds may restrict the stages (e.g. -DPTM_ONLY_STAGES="geometry;sim"); empty = all.
set(PTM_ONLY_STAGES "" CACHE STRING "Build only these stages (empty: all)")
foreach(stage IN LISTS PTM_STAGES)
  if(PTM_ONLY_STAGES AND NOT stage IN_LIST PTM_ONLY_STAGES)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ptm/${stage}/CMakeLists.txt)
    add_subdirectory(ptm/${stage})
  endif()
endforeach()

if(PTM_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/apps/CMakeLists.txt)
  add_subdirectory(apps)
endif()
