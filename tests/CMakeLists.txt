include(GoogleTest)

# Core unit and real-data tests: one binary, one ctest entry per test case.
file(GLOB_RECURSE TRYON_CORE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cc)
add_executable(tryon_core_tests ${TRYON_CORE_TEST_SOURCES} test_data.cc shared_data_fixtures.cc
               independent_measures.cc independent_measures_test.cc
               core/correspondence/body_pair.cc core/correspondence/reference_correspondence.cc)
target_link_libraries(tryon_core_tests PRIVATE tryon_core GTest::gmock GTest::gtest_main)
target_compile_definitions(tryon_core_tests PRIVATE TRYON_DATA_DIR="${TRYON_DATA_DIR}"
                                                   TRYON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_include_directories(tryon_core_tests PRIVATE ${CMAKE_SOURCE_DIR})
gtest_discover_tests(tryon_core_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS core)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/CMakeLists.txt)
  add_subdirectory(e2e)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy/CMakeLists.txt)
  add_subdirectory(deploy)
endif()
