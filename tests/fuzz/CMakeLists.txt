# libFuzzer targets for every decoder and parser of untrusted input (TRYON_FUZZ=ON, clang only),
# with AddressSanitizer and UndefinedBehaviorSanitizer. scripts/fuzz.sh builds and runs them;
# README.md lists the targets. Only the sources the targets need are compiled (instrumented),
# not the whole of core/ (its CGAL-heavy files take minutes each under ASan).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "TRYON_FUZZ needs clang: -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh)")
endif()

set(TRYON_FUZZ_SANITIZERS "address,undefined" CACHE STRING "Sanitizers of the fuzz targets")
# -O1 -g: fast enough to fuzz, readable stacks; asserts stay on (the script builds Debug, so no
# NDEBUG): a failed assert is a finding too. UBSan reports abort (no recovery) so the fuzzer
# records them as crashes.
set(TRYON_FUZZ_COMPILE_OPTIONS
    -fsanitize=fuzzer-no-link,${TRYON_FUZZ_SANITIZERS} -fno-sanitize-recover=all
    -fno-omit-frame-pointer -g -O1)

# Sources clang 14 cannot compile: they capture structured bindings in lambdas (C++20, in clang
# from 16 on). They are compiled with g++ instead, uninstrumented (no coverage, no ASan checks of
# their own accesses; their heap is still ASan's): ValidateBodyTemplate and LoadMakeHumanTemplate,
# MakeSkinWeights/SkinPositions. Once they build with clang, move them to the list below.
set(TRYON_FUZZ_GCC_SOURCES core/body/makehuman_template.cc core/body/skinning.cc)
find_program(TRYON_FUZZ_GXX NAMES g++ REQUIRED)
set(fuzz_gcc_objects)
foreach(source ${TRYON_FUZZ_GCC_SOURCES})
  string(REPLACE "/" "_" stem ${source})
  set(object ${CMAKE_CURRENT_BINARY_DIR}/gcc/${stem}.o)
  add_custom_command(
    OUTPUT ${object}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/gcc
    COMMAND ${TRYON_FUZZ_GXX} -std=c++20 -O1 -g -fno-omit-frame-pointer -I${CMAKE_SOURCE_DIR}
            "-I$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,;-I>"
            -MD -MF ${object}.d -c ${CMAKE_SOURCE_DIR}/${source} -o ${object}
    DEPENDS ${CMAKE_SOURCE_DIR}/${source}
    DEPFILE ${object}.d
    COMMAND_EXPAND_LISTS
    COMMENT "g++ ${source} (clang 14 cannot compile it)")
  list(APPEND fuzz_gcc_objects ${object})
endforeach()

# The instrumented sources: the decoders and parsers, and what they call.
add_library(tryon_fuzz_core STATIC
  ${fuzz_gcc_objects}
  ${CMAKE_SOURCE_DIR}/core/mesh/draco_codec.cc
  ${CMAKE_SOURCE_DIR}/core/mesh/gltf_codec.cc
  ${CMAKE_SOURCE_DIR}/core/mesh/obj_io.cc
  ${CMAKE_SOURCE_DIR}/core/mesh/validate.cc
  ${CMAKE_SOURCE_DIR}/core/body/bvh.cc
  ${CMAKE_SOURCE_DIR}/core/body/mhclo.cc
  ${CMAKE_SOURCE_DIR}/core/body/skeleton.cc
  ${CMAKE_SOURCE_DIR}/core/body/template_file.cc
  ${CMAKE_SOURCE_DIR}/core/correspondence/marker_file.cc
  ${CMAKE_SOURCE_DIR}/core/geometry/mesh_normals.cc
  ${CMAKE_SOURCE_DIR}/core/pattern/vertex_labels.cc
  ${CMAKE_SOURCE_DIR}/core/util/flag_parser.cc)
target_include_directories(tryon_fuzz_core PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_options(tryon_fuzz_core PUBLIC ${TRYON_FUZZ_COMPILE_OPTIONS})
target_link_options(tryon_fuzz_core PUBLIC -fsanitize=${TRYON_FUZZ_SANITIZERS})
target_link_libraries(tryon_fuzz_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings Threads::Threads draco::draco)

# The server's request-side decoding and the CLI's job arguments (which parse --silhouette files).
# The generated protobuf code (tryon_proto) is not instrumented.
add_library(tryon_fuzz_frontends STATIC
  ${CMAKE_SOURCE_DIR}/server/request_meshes.cc
  ${CMAKE_SOURCE_DIR}/client/job_args.cc
  ${CMAKE_SOURCE_DIR}/client/mesh_files.cc
  pattern_view_stub.cc)
target_link_libraries(tryon_fuzz_frontends PUBLIC tryon_fuzz_core tryon_proto gRPC::grpc++)

# Seeds made from the shared data and from tiny synthetic meshes at run time (make_seeds.cc).
add_executable(fuzz_make_seeds make_seeds.cc)
target_link_libraries(fuzz_make_seeds PRIVATE tryon_fuzz_core tryon_proto)

set(TRYON_FUZZ_TARGETS
  draco obj glb bvh template template_json mhclo markers labels silhouette request)
set(fuzz_binaries fuzz_make_seeds)
foreach(name ${TRYON_FUZZ_TARGETS})
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE tryon_fuzz_frontends)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${name} PRIVATE TRYON_DATA_DIR="${TRYON_DATA_DIR}")
  list(APPEND fuzz_binaries fuzz_${name})
endforeach()
# build/fuzz/fuzz_<name>, apart from the server's binaries at the top of the build tree.
set_target_properties(${fuzz_binaries} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
# `cmake --build <dir> --target tryon_fuzz` builds every target and the seed maker.
add_custom_target(tryon_fuzz DEPENDS ${fuzz_binaries})
