# Service tests: a real TryonServer in process on loopback port 0, driven through the client.
file(GLOB TRYON_SERVER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(tryon_server_tests ${TRYON_SERVER_TEST_SOURCES} ${CMAKE_SOURCE_DIR}/tests/test_data.cc
               ${CMAKE_SOURCE_DIR}/tests/independent_measures.cc)
target_link_libraries(tryon_server_tests PRIVATE tryon_server_lib tryon_client_lib GTest::gmock
                      GTest::gtest_main)
target_compile_definitions(tryon_server_tests PRIVATE TRYON_DATA_DIR="${TRYON_DATA_DIR}")
target_include_directories(tryon_server_tests PRIVATE ${CMAKE_SOURCE_DIR})
if(TRYON_SANITIZE MATCHES "thread")
  # TSan slows the job loops ~20x: the latency bounds (a worker freed within 200 ms) scale with it.
  target_compile_definitions(tryon_server_tests PRIVATE TRYON_TIMING_SCALE=20)
endif()
set(TRYON_SERVER_TEST_ENV "")
if(TRYON_SANITIZE MATCHES "thread")
  set(TRYON_SERVER_TEST_ENV "TSAN_OPTIONS=suppressions=${CMAKE_SOURCE_DIR}/tests/tsan.supp")
endif()
gtest_discover_tests(tryon_server_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS server TIMEOUT 300 RUN_SERIAL TRUE
                                ENVIRONMENT "${TRYON_SERVER_TEST_ENV}")
