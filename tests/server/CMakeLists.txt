# Service tests: a real TryonServer in process on loopback port 0, driven through the client.
file(GLOB TRYON_SERVER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(tryon_server_tests ${TRYON_SERVER_TEST_SOURCES} ${CMAKE_SOURCE_DIR}/tests/test_data.cc)
target_link_libraries(tryon_server_tests PRIVATE tryon_server_lib tryon_client_lib GTest::gmock
                      GTest::gtest_main)
target_compile_definitions(tryon_server_tests PRIVATE TRYON_DATA_DIR="${TRYON_DATA_DIR}")
target_include_directories(tryon_server_tests PRIVATE ${CMAKE_SOURCE_DIR})
gtest_discover_tests(tryon_server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS server TIMEOUT 120 RUN_SERIAL TRUE)
