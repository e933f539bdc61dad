# tryon_core: pure C++ geometry and job machinery. No gRPC, no protobuf.
file(GLOB_RECURSE TRYON_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(tryon_core STATIC ${TRYON_CORE_SOURCES})
target_include_directories(tryon_core PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tryon_core
  PUBLIC Eigen3::Eigen absl::status absl::statusor absl::strings Threads::Threads
  PRIVATE draco::draco CGAL::CGAL ${METIS_LIBRARY})
target_include_directories(tryon_core PRIVATE ${METIS_INCLUDE_DIR})
