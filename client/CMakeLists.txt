# tryon_transport: TLS options and channel credentials, shared by the CLI and health_probe.
add_library(tryon_transport STATIC transport_security.cc)
target_link_libraries(tryon_transport PUBLIC gRPC::grpc++ absl::status absl::strings)
target_include_directories(tryon_transport PUBLIC ${CMAKE_SOURCE_DIR})

# tryon_client_lib: everything the CLI does, as a library the end-to-end tests link too.
add_library(tryon_client_lib STATIC
  bench.cc
  commands.cc
  correspondence_view.cc
  demo_meshes.cc
  job_args.cc
  latency_stats.cc
  mesh_files.cc
  pattern_view.cc
  server_process.cc
  tryon_client.cc)
target_link_libraries(tryon_client_lib PUBLIC tryon_core tryon_proto tryon_transport gRPC::grpc++)

add_executable(tryon main.cc)
target_link_libraries(tryon PRIVATE tryon_client_lib)

add_executable(health_probe health_probe.cc)
target_link_libraries(health_probe PRIVATE tryon_proto tryon_transport gRPC::grpc++)
