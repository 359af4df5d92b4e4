# Operations tests: real motion-server processes with the real Prometheus, the Python client and
# the deploy files. They run Debian's python3 (its python3-grpcio), not whatever is first on PATH.
find_program(SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)

# ops_test(NAME SCRIPT TIMEOUT): tests/ops/SCRIPT run as ctest test NAME.
function(ops_test name script timeout)
  add_test(NAME ${name} COMMAND ${SYSTEM_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/${script})
  set_tests_properties(${name} PROPERTIES TIMEOUT ${timeout} ENVIRONMENT
    "OMP_NUM_THREADS=1;MOTION_BINARY_DIR=${PROJECT_BINARY_DIR};MOTION_SOURCE_DIR=${PROJECT_SOURCE_DIR};MOTION_DATA_DIR=${MOTION_DATA_DIR};PYTHONDONTWRITEBYTECODE=1")
endfunction()

ops_test(ops.prometheus prometheus_test.py 300)
ops_test(ops.dashboard dashboard_test.py 300)
ops_test(ops.failover failover_test.py 300)
ops_test(ops.python_client python_client_test.py 300)
ops_test(ops.old_client old_client_test.py 300)
ops_test(ops.k8s_manifests k8s_manifests_test.py 120)
ops_test(ops.containerfile containerfile_test.py 120)
ops_test(ops.fetch_data fetch_data_test.py 600)
