# The extension ptmocap._core: one <stage>.cc per library, each only converting types.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.12 CONFIG REQUIRED)  # 2.12: numpy 2 support

set(binding_srcs module.cc)
set(binding_libs)
set(binding_defs)
foreach(stage IN LISTS PTM_STAGES)
  if(TARGET ptm_${stage} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}.cc)
    list(APPEND binding_srcs ${stage}.cc)
    list(APPEND binding_libs ptm_${stage})
    string(TOUPPER ${stage} STAGE)
    list(APPEND binding_defs PTM_HAVE_${STAGE}=1)
  endif()
endforeach()
if(NOT TARGET ptm_camera)  # camera.cc binds the GenICam options (header-only) in every build
  list(APPEND binding_srcs camera.cc)
endif()
if(TARGET ptm_hw_sim)  # hw.cc binds the simulated drivers too (tests, calibration dry runs)
  list(APPEND binding_libs ptm_hw_sim)
endif()

pybind11_add_module(_core ${binding_srcs})
target_link_libraries(_core PRIVATE ${binding_libs})
target_compile_definitions(_core PRIVATE ${binding_defs} PTM_VERSION="${PROJECT_VERSION}")
ptm_target_defaults(_core)
if(PTM_SANITIZE)
  # The interpreter is not sanitized; the extension must not be either (it would need LD_PRELOAD).
  target_compile_options(_core PRIVATE -fno-sanitize=all)
endif()

# Developer builds: put the extension where `python/` + this build dir on sys.path find it.
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/ptmocap)
install(TARGETS _core LIBRARY DESTINATION ptmocap)
