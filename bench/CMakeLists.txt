# Each bench/bench_*.cc is one Google Benchmark program (build/bench/bench_*).
file(GLOB TRYON_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cc)
foreach(src ${TRYON_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE tryon_core benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE TRYON_DATA_DIR="${TRYON_DATA_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()
