# tryon_server_lib: the gRPC service (moves bytes, validates, queues, reports); main is separate
# so the end-to-end tests can run a real server in process.
add_library(tryon_server_lib STATIC
  body_models.cc
  job.cc
  job_executor.cc
  job_registry.cc
  metrics.cc
  request_meshes.cc
  server_config.cc
  sha256.cc
  status_convert.cc
  tls_credentials.cc
  stream_notifier.cc
  tryon_server.cc
  tryon_service.cc
  warm_start.cc
  tenant_auth.cc
  worker_pool.cc)
find_package(OpenSSL REQUIRED)
target_link_libraries(tryon_server_lib
  PUBLIC tryon_core tryon_proto gRPC::grpc++ gRPC::grpc++_reflection spdlog::spdlog
         prometheus-cpp::core prometheus-cpp::pull OpenSSL::Crypto)

add_executable(tryon-server main.cc)
target_link_libraries(tryon-server PRIVATE tryon_server_lib)
