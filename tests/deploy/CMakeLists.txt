# Offline checks of the deployment files: Dockerfile, .dockerignore, deploy/ (Compose, Kubernetes,
# Prometheus). No container engine or cluster is needed; a missing tool makes a test "Skipped".
#   ctest -L deploy --output-on-failure
set(TRYON_DEPLOY_CHECK ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.sh)
find_program(TRYON_BASH bash REQUIRED)

foreach(check yamllint promtool_config promtool_rules dockerfile k8s compose runtime_pkgs runtime_libs)
  add_test(NAME deploy.${check}
           COMMAND ${TRYON_BASH} ${TRYON_DEPLOY_CHECK} ${check} ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  set_tests_properties(deploy.${check} PROPERTIES LABELS deploy SKIP_RETURN_CODE 77 TIMEOUT 120)
endforeach()

# deploy.runtime_libs inspects the built binaries (ldd); it reports "Skipped" until they exist.
