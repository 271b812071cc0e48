# The sources of dich_algo and of its tests, as absolute paths: plugins/dich/CMakeLists.txt builds them for the
# host, plugins/dich/cross/CMakeLists.txt for arm64 under qemu (scripts/arm64-test.sh). The kernels of each
# instruction set are compiled only for their architecture (the portable float reference everywhere).
set(_dich_dir "${CMAKE_CURRENT_LIST_DIR}/..")
set(dich_algo_sources
  ${_dich_dir}/lib/src/params.cpp
  ${_dich_dir}/lib/src/difference_image.cpp
  ${_dich_dir}/lib/src/aroi.cpp
  ${_dich_dir}/lib/src/similarity.cpp
  ${_dich_dir}/lib/src/teach_memory.cpp
  ${_dich_dir}/lib/src/pairing.cpp
  ${_dich_dir}/lib/src/shift.cpp
  ${_dich_dir}/lib/src/localizer.cpp
  ${_dich_dir}/lib/src/evaluation.cpp
  ${_dich_dir}/lib/src/image_file.cpp
  ${_dich_dir}/lib/src/synthetic.cpp)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND dich_algo_sources
    ${_dich_dir}/lib/src/similarity_x86_avx2.cpp
    ${_dich_dir}/lib/src/similarity_x86_avx512.cpp)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  list(APPEND dich_algo_sources ${_dich_dir}/lib/src/similarity_arm_neon.cpp)
endif()
set(dich_algo_test_sources
  ${_dich_dir}/tests/test_difference.cpp
  ${_dich_dir}/tests/test_aroi.cpp
  ${_dich_dir}/tests/test_similarity.cpp
  ${_dich_dir}/tests/test_pairing_shift.cpp
  ${_dich_dir}/tests/test_teach_memory.cpp
  ${_dich_dir}/tests/test_corridor.cpp)
