# End-to-end tests: a real tryon-server process driven from Python (grpcio) and through the tryon
# CLI. They need Debian's python3-grpcio and python3-protobuf for /usr/bin/python3.
#   ctest -L e2e --output-on-failure
set(TRYON_E2E_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with grpcio and protobuf for the e2e tests")
find_program(TRYON_GRPC_PYTHON_PLUGIN grpc_python_plugin HINTS /usr/bin REQUIRED)

# Python stubs, generated flat into one directory (tryon_pb2.py, tryon_pb2_grpc.py, health_pb2.py,
# health_pb2_grpc.py). Each proto is compiled from its own directory: a generated package named
# "grpc" (grpc/health/v1/...) would shadow grpcio itself. Neither proto imports another one.
set(TRYON_E2E_STUBS_DIR ${CMAKE_CURRENT_BINARY_DIR}/pystubs)
set(TRYON_E2E_STUBS)
get_filename_component(TRYON_E2E_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../../proto ABSOLUTE)
foreach(proto ${TRYON_E2E_PROTO_DIR}/tryon/v1/tryon.proto
              ${TRYON_E2E_PROTO_DIR}/grpc/health/v1/health.proto)
  get_filename_component(dir ${proto} DIRECTORY)
  get_filename_component(stem ${proto} NAME_WE)
  set(outs ${TRYON_E2E_STUBS_DIR}/${stem}_pb2.py ${TRYON_E2E_STUBS_DIR}/${stem}_pb2_grpc.py)
  add_custom_command(
    OUTPUT ${outs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${TRYON_E2E_STUBS_DIR}
    COMMAND protobuf::protoc --proto_path=${dir}
      --python_out=${TRYON_E2E_STUBS_DIR} --grpc_python_out=${TRYON_E2E_STUBS_DIR}
      --plugin=protoc-gen-grpc_python=${TRYON_GRPC_PYTHON_PLUGIN} ${stem}.proto
    DEPENDS ${proto} protobuf::protoc
    WORKING_DIRECTORY ${dir}
    COMMENT "protoc (python) ${stem}.proto")
  list(APPEND TRYON_E2E_STUBS ${outs})
endforeach()
add_custom_target(tryon_e2e_python_stubs ALL DEPENDS ${TRYON_E2E_STUBS})

# Each script takes: SERVER_BINARY CLI_BINARY STUBS_DIR DATA_DIR
foreach(name python_interop cli)
  add_test(NAME e2e.${name}
           COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.py
                   $<TARGET_FILE:tryon-server> $<TARGET_FILE:tryon> ${TRYON_E2E_STUBS_DIR}
                   ${TRYON_DATA_DIR})
  set_tests_properties(e2e.${name} PROPERTIES LABELS e2e TIMEOUT 120
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")
endforeach()

add_test(NAME e2e.health_probe
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/health_probe_test.py
                 $<TARGET_FILE:tryon-server> $<TARGET_FILE:health_probe>)
set_tests_properties(e2e.health_probe PROPERTIES LABELS e2e TIMEOUT 60
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")

# TLS and mutual TLS between the server, the CLI and health_probe, with certificates made by the
# openssl command line (missing: skipped, exit 77).
add_test(NAME e2e.tls
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tls_test.py
                 $<TARGET_FILE:tryon-server> $<TARGET_FILE:tryon> $<TARGET_FILE:health_probe>)
set_tests_properties(e2e.tls PROPERTIES LABELS e2e TIMEOUT 120 SKIP_RETURN_CODE 77
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")

# tryon's Draco output read by Google's draco3d from npm (the decoder three.js' DRACOLoader runs):
# point i is vertex i in sequential files, vertex_id names the points of Edgebreaker ones. Needs
# node and `npm ci` in tests/e2e/draco3d (scripts/install-deps.sh does both); without them the
# test is skipped (exit 77) and says what is missing.
find_program(TRYON_NODE node)
if(TRYON_NODE)
  add_test(NAME e2e.draco3d_vertex_order
           COMMAND ${TRYON_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/draco3d/draco_vertex_order_test.js
                   $<TARGET_FILE:tryon> ${CMAKE_CURRENT_BINARY_DIR}/draco3d ${TRYON_DATA_DIR})
else()
  add_test(NAME e2e.draco3d_vertex_order
           COMMAND sh -c "echo 'SKIPPED: node not found; scripts/install-deps.sh installs nodejs and npm'; exit 77")
endif()
set_tests_properties(e2e.draco3d_vertex_order PROPERTIES LABELS e2e TIMEOUT 60 SKIP_RETURN_CODE 77)

# examples/node/transfer.js, the Node client a shop can start from, against a real server (needs
# node and `npm ci` in examples/node, which scripts/install-deps.sh does; else skipped, exit 77).
add_test(NAME e2e.node_example
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/node_example_test.py
                 $<TARGET_FILE:tryon-server> ${CMAKE_CURRENT_BINARY_DIR}/node_example)
set_tests_properties(e2e.node_example PROPERTIES LABELS e2e TIMEOUT 120 SKIP_RETURN_CODE 77
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")

# glTF results: the CLI's .glb from a real server, checked by the Khronos glTF validator and by
# draco3d (tests/e2e/gltf, npm packages installed by scripts/install-deps.sh; else skipped, 77).
add_test(NAME e2e.gltf
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/gltf_test.py
                 $<TARGET_FILE:tryon-server> $<TARGET_FILE:tryon> ${CMAKE_CURRENT_BINARY_DIR}/gltf
                 ${TRYON_DATA_DIR})
set_tests_properties(e2e.gltf PROPERTIES LABELS e2e TIMEOUT 180 SKIP_RETURN_CODE 77
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")

# examples/python/transfer.py, the Python client a shop can start from (Debian's grpcio, inputs
# encoded by the tryon CLI, the result as raw positions), against a real server with --check. It
# needs the stubs of tryon_e2e_python_stubs (built with ALL); without them ctest reports it not
# run, naming the missing files.
add_test(NAME e2e.python_example
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_example_test.py
                 $<TARGET_FILE:tryon-server> $<TARGET_FILE:tryon> ${TRYON_E2E_STUBS_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/python_example)
set_tests_properties(e2e.python_example PROPERTIES LABELS e2e TIMEOUT 120
                     REQUIRED_FILES "${TRYON_E2E_STUBS}"
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")

# Tenants: a server with --auth-tokens, the CLI's --token-file and TRYON_TOKEN, grpcio's bearer
# metadata, one tenant's job unknown to another.
add_test(NAME e2e.tenants
         COMMAND ${TRYON_E2E_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tenant_test.py
                 $<TARGET_FILE:tryon-server> $<TARGET_FILE:tryon> ${TRYON_E2E_STUBS_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/tenants)
set_tests_properties(e2e.tenants PROPERTIES LABELS e2e TIMEOUT 120
                     REQUIRED_FILES "${TRYON_E2E_STUBS}"
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONUNBUFFERED=1")
