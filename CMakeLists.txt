cmake_minimum_required(VERSION 3.10)
project(wide_baseline_stereo)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
# -Werror only where CI asks for it (scripts/test passes -DWBS_WERROR=ON).
option(WBS_WERROR "Treat warnings as errors" OFF)
if(WBS_WERROR)
  add_compile_options(-Werror)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(catkin REQUIRED COMPONENTS
  roscpp roslib rosbag std_msgs sensor_msgs stereo_msgs geometry_msgs nav_msgs tf2_msgs cv_bridge
  camera_calibration_parsers message_generation nodelet pluginlib image_transport tf2_ros tf2_eigen
  diagnostic_updater dynamic_reconfigure std_srvs)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d video)
find_package(Eigen3 REQUIRED)
find_package(Ceres REQUIRED)
find_package(PCL REQUIRED COMPONENTS common io)
find_package(GDAL REQUIRED)  # the terrain map's GeoTIFF (Debian's libgdal-dev)

add_message_files(FILES ScdqemPairScore.msg ScdqemDatasetScore.msg WideBaselineMotion.msg)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)
generate_dynamic_reconfigure_options(cfg/WideBaselineStereo.cfg)

catkin_package(
  INCLUDE_DIRS include
  LIBRARIES wide_baseline_stereo_common wide_baseline_stereo_scoring wide_baseline_stereo_stereo
    wide_baseline_stereo_simulation wide_baseline_stereo_nodelet
  CATKIN_DEPENDS roscpp roslib rosbag std_msgs sensor_msgs stereo_msgs geometry_msgs nav_msgs
    tf2_msgs cv_bridge camera_calibration_parsers message_runtime nodelet image_transport tf2_ros
    diagnostic_updater dynamic_reconfigure std_srvs
  DEPENDS OpenCV CERES PCL)

# ---- ROS-free core: every algorithm lives here; it never links catkin libraries. ----
# One library per family, so that each one's dependencies are plain:
#   common      the option tables and JSON/YAML helpers every family uses (OpenCV core)
#   scoring     the stereo-data scorer: SURF, features, SCDQEM, dataset readers, reports (no Ceres)
#   stereo      the wide-baseline pipeline, in sub-families that use only those above them:
#               geometry (camera, rectification, triangulation), dense (matching and its SIMD
#               kernels), motion (features, bundle, dense refinement, gyro prior), pipeline
#               (the pair pipeline and the frame buffer) (Ceres, PCL)
#   evaluation  truth comparison, surveyed depth and the OpenCV motion baseline: what the tests,
#               benchmarks and the demo's summary measure with; the nodelet does not link it
#   simulation  the terrain simulator: world, renderer, rover path (no Ceres, no PCL)
set(WBS_INCLUDE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
add_library(wide_baseline_stereo_common src/core/options_io.cpp)
target_include_directories(wide_baseline_stereo_common PUBLIC ${WBS_INCLUDE})
target_include_directories(wide_baseline_stereo_common SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(wide_baseline_stereo_common PUBLIC opencv_core)

add_library(wide_baseline_stereo_scoring
  src/core/scoring/surf.cpp
  src/core/scoring/features.cpp
  src/core/scoring/descriptor_match.cpp
  src/core/scoring/descriptor_match_avx2.cpp
  src/core/scoring/scdqem.cpp
  src/core/scoring/scdqem_options.cpp
  src/core/scoring/dataset_io.cpp
  src/core/scoring/stamp_pairing.cpp
  src/core/scoring/score_report.cpp)
target_link_libraries(wide_baseline_stereo_scoring PUBLIC wide_baseline_stereo_common ${OpenCV_LIBS})

add_library(wide_baseline_stereo_stereo
  src/core/stereo/geometry/pinhole_camera.cpp
  src/core/stereo/geometry/rectification.cpp
  src/core/stereo/geometry/triangulation.cpp
  src/core/stereo/dense/dense_matching.cpp
  src/core/stereo/dense/sgm_kernel.cpp
  src/core/stereo/dense/sgm_kernel_avx2.cpp
  src/core/stereo/dense/sgm_kernel_sse41.cpp
  src/core/stereo/motion/motion_features.cpp
  src/core/stereo/motion/motion_refinement.cpp
  src/core/stereo/motion/motion_options.cpp
  src/core/stereo/motion/motion_bundle.cpp
  src/core/stereo/motion/motion_dense.cpp
  src/core/stereo/motion/gyro_prior.cpp
  src/core/stereo/motion/motion_io.cpp
  src/core/stereo/motion/motion_covariance.cpp
  src/core/stereo/pipeline/pair_pipeline.cpp
  src/core/stereo/pipeline/frame_buffer.cpp)
target_include_directories(wide_baseline_stereo_stereo SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
# The ml_sgm kernel again for AVX2 and for SSE4.1, chosen at run time (x86 only; the baseline
# build serves the rest).
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mavx2 WBS_COMPILER_HAS_AVX2)
if(WBS_COMPILER_HAS_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|i.86")
  set_source_files_properties(src/core/stereo/dense/sgm_kernel_avx2.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx2" COMPILE_DEFINITIONS WBS_SGM_AVX2)
  # And for SSE4.1: 128-bit vectors with a byte shuffle, for x86 CPUs without AVX2.
  set_source_files_properties(src/core/stereo/dense/sgm_kernel_sse41.cpp PROPERTIES
    COMPILE_OPTIONS "-msse4.1" COMPILE_DEFINITIONS WBS_SGM_SSE41)
  # The descriptor matcher too (scoring library), with FMA: chosen where the CPU has both.
  set_source_files_properties(src/core/scoring/descriptor_match_avx2.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx2;-mfma" COMPILE_DEFINITIONS WBS_MATCH_AVX2)
endif()
target_link_libraries(wide_baseline_stereo_stereo PUBLIC wide_baseline_stereo_common ${OpenCV_LIBS}
  Eigen3::Eigen Ceres::ceres ${PCL_LIBRARIES})

add_library(wide_baseline_stereo_simulation
  src/core/simulation/terrain_world.cpp
  src/core/simulation/terrain_render.cpp
  src/core/simulation/rover_path.cpp
  src/core/simulation/image_sequence.cpp)
target_link_libraries(wide_baseline_stereo_simulation PUBLIC wide_baseline_stereo_common ${OpenCV_LIBS}
  Eigen3::Eigen)

# The terrain map: every pair's cloud fused into one elevation grid (Eigen only).
add_library(wide_baseline_stereo_mapping src/core/mapping/terrain_map.cpp src/core/mapping/dem_files.cpp)
target_include_directories(wide_baseline_stereo_mapping SYSTEM PRIVATE ${GDAL_INCLUDE_DIRS})
target_link_libraries(wide_baseline_stereo_mapping PUBLIC wide_baseline_stereo_common Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE GDAL::GDAL)

add_library(wide_baseline_stereo_evaluation
  src/core/evaluation/truth_comparison.cpp
  src/core/evaluation/surveyed_depth.cpp
  src/core/evaluation/motion_opencv.cpp)
target_link_libraries(wide_baseline_stereo_evaluation PUBLIC wide_baseline_stereo_stereo ${OpenCV_LIBS})

# All three product families, for the adapters and the core's tests.
add_library(wide_baseline_stereo_core INTERFACE)
target_link_libraries(wide_baseline_stereo_core INTERFACE wide_baseline_stereo_scoring
  wide_baseline_stereo_stereo wide_baseline_stereo_simulation wide_baseline_stereo_mapping)
set(WBS_CORE_LIBRARIES wide_baseline_stereo_common wide_baseline_stereo_scoring
  wide_baseline_stereo_stereo wide_baseline_stereo_simulation wide_baseline_stereo_mapping
  wide_baseline_stereo_evaluation)

# ---- ROS adapters ----
add_library(wide_baseline_stereo_ros
  src/ros/image_conversions.cpp
  src/ros/bag_scoring.cpp
  src/ros/score_messages.cpp
  src/ros/dataset_bag_writer.cpp
  src/ros/rover_bag_writer.cpp
  src/ros/ros_parameters.cpp
  src/ros/cloud_conversions.cpp)
target_include_directories(wide_baseline_stereo_ros PUBLIC src/ros)
target_include_directories(wide_baseline_stereo_ros SYSTEM PUBLIC ${catkin_INCLUDE_DIRS})
target_link_libraries(wide_baseline_stereo_ros PUBLIC wide_baseline_stereo_core ${catkin_LIBRARIES})
add_dependencies(wide_baseline_stereo_ros ${PROJECT_NAME}_generate_messages_cpp
  ${PROJECT_NAME}_gencfg ${catkin_EXPORTED_TARGETS})

# What a simulator or surveyed bag's outputs score against its truth: demo_summary and the
# rostests' nodes, not the nodelet.
add_library(wide_baseline_stereo_ros_evaluation src/ros/stereo_output_evaluation.cpp)
target_link_libraries(wide_baseline_stereo_ros_evaluation PUBLIC wide_baseline_stereo_ros
  wide_baseline_stereo_evaluation)

# The nodelet (a plugin, nodelet_plugins.xml) and the same class as a standalone node.
add_library(wide_baseline_stereo_nodelet src/ros/wide_baseline_stereo_nodelet.cpp src/ros/terrain_map_nodelet.cpp)
target_link_libraries(wide_baseline_stereo_nodelet wide_baseline_stereo_ros)

# Executables: ROS tools link the adapter library, the others only the core.
set(WBS_ROS_TOOLS scdqem_scorer:src/ros/scdqem_scorer_main.cpp
  dataset_to_bag:src/ros/dataset_to_bag_main.cpp
  terrain_simulator:src/ros/terrain_simulator_main.cpp
  sequence_to_bag:src/ros/sequence_to_bag_main.cpp
  wide_baseline_pair:src/ros/wide_baseline_pair_main.cpp
  wide_baseline_stereo_node:src/ros/wide_baseline_stereo_node.cpp
  demo_summary:src/ros/demo_summary_main.cpp
  cloud_to_dem:src/ros/cloud_to_dem_main.cpp)
# name:source:the core families it links (scoring+stereo = the stereo tools that read datasets).
set(WBS_CORE_TOOLS stereo_match:src/tools/stereo_match.cpp:scoring+stereo
  scdqem_benchmark:src/tools/scdqem_benchmark.cpp:scoring
  scdqem_merge:src/tools/scdqem_merge.cpp:scoring
  terrain_benchmark:src/tools/terrain_benchmark.cpp:simulation
  motion_benchmark:src/tools/motion_benchmark.cpp:evaluation+simulation
  dense_benchmark:src/tools/dense_benchmark.cpp:scoring+stereo
  range_benchmark:src/tools/range_benchmark.cpp:evaluation+simulation
  terrain_map_benchmark:src/tools/terrain_map_benchmark.cpp:mapping+simulation+stereo
  terrain_map_accuracy:src/tools/terrain_map_accuracy.cpp:evaluation+mapping+simulation)
set(WBS_EXECUTABLES)
foreach(entry IN LISTS WBS_ROS_TOOLS WBS_CORE_TOOLS)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 source)
  add_executable(${name} ${source})
  if(entry IN_LIST WBS_ROS_TOOLS)
    target_link_libraries(${name} wide_baseline_stereo_ros wide_baseline_stereo_nodelet)
  else()
    list(GET parts 2 families)
    string(REPLACE "+" ";" families ${families})
    foreach(family IN LISTS families)
      target_link_libraries(${name} wide_baseline_stereo_${family})
    endforeach()
  endif()
  list(APPEND WBS_EXECUTABLES ${name})
endforeach()
target_link_libraries(demo_summary wide_baseline_stereo_ros_evaluation)
# scdqem_merge reads the scorer's JSON reports (Debian's libjsoncpp-dev).
if(NOT TARGET JsonCpp::JsonCpp)  # PCL's dependencies may have found it already
  find_package(jsoncpp REQUIRED)
endif()
target_link_libraries(scdqem_merge JsonCpp::JsonCpp)

install(TARGETS ${WBS_CORE_LIBRARIES} wide_baseline_stereo_ros wide_baseline_stereo_ros_evaluation
  wide_baseline_stereo_nodelet
  ${WBS_EXECUTABLES}
  ARCHIVE DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  LIBRARY DESTINATION ${CATKIN_PACKAGE_LIB_DESTINATION}
  RUNTIME DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})
install(DIRECTORY include/${PROJECT_NAME}/ DESTINATION ${CATKIN_PACKAGE_INCLUDE_DESTINATION})
install(DIRECTORY launch config DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})
install(FILES nodelet_plugins.xml DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  find_package(roslaunch REQUIRED)
  roslaunch_add_file_check(launch)

  set(WBS_FIXTURES ${CMAKE_CURRENT_SOURCE_DIR}/test/fixtures)
  # ../shared/data when this checkout sits next to it; tests skip with a message otherwise.
  get_filename_component(WBS_REAL_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR} REALPATH)
  get_filename_component(WBS_SHARED_DATA ${WBS_REAL_SOURCE_DIR}/../shared/data ABSOLUTE)
  if(DEFINED ENV{WBS_DATA_DIR})
    set(WBS_SHARED_DATA $ENV{WBS_DATA_DIR})
  endif()
  set(WBS_TEST_OUT ${CMAKE_CURRENT_BINARY_DIR}/test_output)
  file(MAKE_DIRECTORY ${WBS_TEST_OUT})

  catkin_add_gtest(test_core
    test/test_surf.cpp test/test_scdqem.cpp test/test_dataset_io.cpp
    test/test_stamp_pairing.cpp test/test_options.cpp test/test_terrain_simulator.cpp
    test/test_motion_refinement.cpp test/test_dense_matching.cpp test/test_rectification.cpp
    test/test_triangulation.cpp test/test_pair_pipeline.cpp test/test_image_sequence.cpp
    test/test_terrain_map.cpp
    test/gtest_main.cpp)
  target_link_libraries(test_core wide_baseline_stereo_core wide_baseline_stereo_evaluation)
  target_compile_definitions(test_core PRIVATE
    WBS_FIXTURES="${WBS_FIXTURES}" WBS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config"
    WBS_TEST_OUT="${WBS_TEST_OUT}")

  # The ml_sgm kernel's baseline SIMD build against its scalar reference, from the kernel's
  # sources alone (OpenCV's intrinsics are headers): for this host, and for ARM (NEON) with
  # Debian's cross compiler, run under qemu (scripts/test installs both; about 30 s).
  set(WBS_KERNEL_CHECK_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test/sgm_kernel_cross_check.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/core/stereo/dense/sgm_kernel.cpp)
  set(WBS_KERNEL_CHECK_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/src/core/stereo/dense/sgm_kernel.h
    ${CMAKE_CURRENT_SOURCE_DIR}/src/core/stereo/dense/sgm_kernel_simd.inl.h
    ${CMAKE_CURRENT_SOURCE_DIR}/src/core/stereo/dense/sgm_band_buffers.h)
  add_executable(sgm_kernel_cross_check EXCLUDE_FROM_ALL ${WBS_KERNEL_CHECK_SOURCES})
  target_include_directories(sgm_kernel_cross_check SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  add_dependencies(tests sgm_kernel_cross_check)
  add_test(NAME sgm_kernel_host COMMAND sgm_kernel_cross_check)
  find_program(WBS_AARCH64_CXX aarch64-linux-gnu-g++)
  find_program(WBS_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
  if(WBS_AARCH64_CXX AND WBS_QEMU_AARCH64)
    set(WBS_KERNEL_CHECK_ARM64 ${CMAKE_CURRENT_BINARY_DIR}/sgm_kernel_cross_check_arm64)
    set(WBS_KERNEL_CHECK_INCLUDES)
    foreach(directory ${OpenCV_INCLUDE_DIRS})
      list(APPEND WBS_KERNEL_CHECK_INCLUDES -isystem ${directory})
    endforeach()
    # cvconfig.h sits in the host's multiarch folder; it holds no instruction-set settings.
    add_custom_command(OUTPUT ${WBS_KERNEL_CHECK_ARM64}
      COMMAND ${WBS_AARCH64_CXX} -std=c++17 -O3 -DNDEBUG -static -Wall -Wextra ${WBS_KERNEL_CHECK_INCLUDES}
        -isystem /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/opencv4
        ${WBS_KERNEL_CHECK_SOURCES} -o ${WBS_KERNEL_CHECK_ARM64}
      DEPENDS ${WBS_KERNEL_CHECK_SOURCES} ${WBS_KERNEL_CHECK_HEADERS}
      COMMENT "Cross-compiling the ml_sgm kernel check for aarch64 (NEON)" VERBATIM)
    add_custom_target(sgm_kernel_cross_check_arm64 DEPENDS ${WBS_KERNEL_CHECK_ARM64})
    add_dependencies(tests sgm_kernel_cross_check_arm64)
    add_test(NAME sgm_kernel_neon_qemu COMMAND ${WBS_QEMU_AARCH64} ${WBS_KERNEL_CHECK_ARM64})
  else()
    message(WARNING "aarch64-linux-gnu-g++ or qemu-aarch64 not found: the NEON kernel check is skipped")
  endif()

  # Leaks: the buffer, pipeline and geometry tests under valgrind (about 20 s).
  find_program(VALGRIND_PROGRAM valgrind)
  if(VALGRIND_PROGRAM)
    add_test(NAME valgrind_core_leaks COMMAND ${VALGRIND_PROGRAM} --leak-check=full
      --errors-for-leak-kinds=definite --error-exitcode=3 $<TARGET_FILE:test_core>
      --gtest_filter=FrameBuffer*:PoseHistory*:PipelineOptions*:ProcessPair.BadInput*:Rectification*:Triangulation*:StampPairing*)
  else()
    message(WARNING "valgrind not found: the leak test is skipped")
  endif()

  # Bags through the ROS adapter, no roscore: conversion, bad messages, real-data regression.
  catkin_add_gtest(test_bag_scoring test/test_bag_scoring.cpp test/test_ros_conversions.cpp test/gtest_main.cpp)
  target_link_libraries(test_bag_scoring wide_baseline_stereo_ros wide_baseline_stereo_evaluation)
  add_dependencies(test_bag_scoring terrain_simulator wide_baseline_pair sequence_to_bag cloud_to_dem)
  target_compile_definitions(test_bag_scoring PRIVATE
    WBS_SIMULATOR="$<TARGET_FILE:terrain_simulator>" WBS_PAIR_TOOL="$<TARGET_FILE:wide_baseline_pair>"
    WBS_SEQUENCE_TOOL="$<TARGET_FILE:sequence_to_bag>" WBS_CLOUD_TO_DEM="$<TARGET_FILE:cloud_to_dem>"
    WBS_FIXTURES="${WBS_FIXTURES}" WBS_SHARED_DATA="${WBS_SHARED_DATA}"
    WBS_TEST_OUT="${WBS_TEST_OUT}" WBS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

  # rostest: the scorer publishes its messages; a listener checks their values.
  # The executables as users run them.
  catkin_add_gtest(test_scorer_cli test/test_scorer_cli.cpp test/gtest_main.cpp)
  add_dependencies(test_scorer_cli scdqem_scorer scdqem_merge dataset_to_bag stereo_match)
  target_link_libraries(test_scorer_cli JsonCpp::JsonCpp)
  target_compile_definitions(test_scorer_cli PRIVATE
    WBS_SCORER="$<TARGET_FILE:scdqem_scorer>" WBS_IMPORTER="$<TARGET_FILE:dataset_to_bag>"
    WBS_MERGE="$<TARGET_FILE:scdqem_merge>"
    WBS_STEREO_MATCH="$<TARGET_FILE:stereo_match>"
    WBS_FIXTURES="${WBS_FIXTURES}" WBS_TEST_OUT="${WBS_TEST_OUT}")

  # The fixture bag is generated into the build tree by dataset_to_bag itself.
  set(WBS_FIXTURE_BAG ${WBS_TEST_OUT}/middlebury2003_fixture.bag)
  add_custom_command(OUTPUT ${WBS_FIXTURE_BAG}
    COMMAND dataset_to_bag --format middlebury2003 ${WBS_FIXTURES}/middlebury2003 ${WBS_FIXTURE_BAG}
    DEPENDS dataset_to_bag ${WBS_FIXTURES}/middlebury2003/tsukuba/imL.png
    COMMENT "Writing the fixture bag ${WBS_FIXTURE_BAG}")
  add_custom_target(wbs_fixture_bag DEPENDS ${WBS_FIXTURE_BAG})
  # add_rostest_gtest takes no ARGS, so the test executable is declared by hand.
  add_executable(test_scorer_publish EXCLUDE_FROM_ALL test/test_scorer_publish.cpp)
  target_include_directories(test_scorer_publish SYSTEM PRIVATE ${GTEST_INCLUDE_DIRS})
  target_link_libraries(test_scorer_publish wide_baseline_stereo_ros ${GTEST_LIBRARIES})
  add_dependencies(tests test_scorer_publish wbs_fixture_bag scdqem_scorer)
  add_rostest(test/scorer_publish.test ARGS bag:=${WBS_FIXTURE_BAG}
    DEPENDENCIES test_scorer_publish wbs_fixture_bag scdqem_scorer)

  # The nodelet end to end on simulator bags, generated into the build tree.
  foreach(scenario mars_yard desert_ridge)
    set(bag ${WBS_TEST_OUT}/${scenario}.bag)
    add_custom_command(OUTPUT ${bag}
      COMMAND terrain_simulator --scenario ${CMAKE_CURRENT_SOURCE_DIR}/config/scenarios/${scenario}.yaml
        --seed 1 --out ${bag}
      DEPENDS terrain_simulator ${CMAKE_CURRENT_SOURCE_DIR}/config/scenarios/${scenario}.yaml
      COMMENT "Simulating ${bag}")
    add_custom_target(wbs_${scenario}_bag DEPENDS ${bag})
    add_dependencies(tests wbs_${scenario}_bag)
    add_rostest(test/nodelet_${scenario}.test ARGS bag:=${bag}
      DEPENDENCIES test_nodelet_e2e wbs_${scenario}_bag wide_baseline_stereo_nodelet)
  endforeach()
  # The paper's 5 m pair: the same desert_ridge bag, paired 5 m apart (config/desert_ridge_5m.yaml).
  add_rostest(test/nodelet_desert_ridge_5m.test ARGS bag:=${WBS_TEST_OUT}/desert_ridge.bag
    DEPENDENCIES test_nodelet_e2e wbs_desert_ridge_bag wide_baseline_stereo_nodelet)
  # The same pair with the simulator's gyro as the rotation prior.
  add_rostest(test/nodelet_desert_ridge_imu.test ARGS bag:=${WBS_TEST_OUT}/desert_ridge.bag
    DEPENDENCIES test_nodelet_e2e wbs_desert_ridge_bag wide_baseline_stereo_nodelet)
  # Far terrain: a 45 m desert_ridge traverse paired by config/far_terrain.yaml's accuracy policy.
  set(WBS_TRAVERSE_BAG ${WBS_TEST_OUT}/desert_ridge_traverse.bag)
  add_custom_command(OUTPUT ${WBS_TRAVERSE_BAG}
    COMMAND terrain_simulator --scenario ${CMAKE_CURRENT_SOURCE_DIR}/config/scenarios/desert_ridge.yaml
      --seed 1 --path.frames 19 --out ${WBS_TRAVERSE_BAG}
    DEPENDS terrain_simulator ${CMAKE_CURRENT_SOURCE_DIR}/config/scenarios/desert_ridge.yaml
    COMMENT "Simulating ${WBS_TRAVERSE_BAG}")
  add_custom_target(wbs_desert_ridge_traverse_bag DEPENDS ${WBS_TRAVERSE_BAG})
  add_dependencies(tests wbs_desert_ridge_traverse_bag)
  add_rostest(test/nodelet_far_terrain.test ARGS bag:=${WBS_TRAVERSE_BAG}
    DEPENDENCIES test_nodelet_e2e wbs_desert_ridge_traverse_bag wide_baseline_stereo_nodelet)
  # A real sequence (issue 16): Herz-Jesu-P8 through sequence_to_bag, where ../shared/data has it.
  set(WBS_HERZJESU ${WBS_SHARED_DATA}/strecha-herzjesu-P8)
  if(IS_DIRECTORY ${WBS_HERZJESU})
    set(bag ${WBS_TEST_OUT}/herzjesu.bag)
    add_custom_command(OUTPUT ${bag}
      COMMAND sequence_to_bag --format strecha ${WBS_HERZJESU}/images ${WBS_HERZJESU}/gt_dense_cameras ${bag}
      DEPENDS sequence_to_bag
      COMMENT "Importing Herz-Jesu-P8 into ${bag}")
    add_custom_target(wbs_herzjesu_bag DEPENDS ${bag})
    add_dependencies(tests wbs_herzjesu_bag)
    add_rostest(test/nodelet_herzjesu.test ARGS bag:=${bag}
      DEPENDENCIES test_nodelet_e2e wbs_herzjesu_bag wide_baseline_stereo_nodelet)
  elseif("$ENV{WBS_REQUIRE_DATA}" STREQUAL "1")
    message(FATAL_ERROR "${WBS_HERZJESU} is absent and WBS_REQUIRE_DATA=1 requires it "
                        "(set WBS_DATA_DIR to the folder holding the datasets)")
  else()
    message(STATUS "${WBS_HERZJESU} is absent: the Herz-Jesu rostest is not registered")
  endif()
  foreach(test_node test_nodelet_e2e test_nodelet_bad_input test_nodelet_soak test_nodelet_reload)
    add_executable(${test_node} EXCLUDE_FROM_ALL test/${test_node}.cpp)
    target_include_directories(${test_node} SYSTEM PRIVATE ${GTEST_INCLUDE_DIRS})
    target_link_libraries(${test_node} wide_baseline_stereo_ros_evaluation ${GTEST_LIBRARIES})
    add_dependencies(tests ${test_node} wide_baseline_stereo_nodelet)
  endforeach()
  add_rostest(test/nodelet_bad_input.test DEPENDENCIES test_nodelet_bad_input wide_baseline_stereo_nodelet)
  add_rostest(test/nodelet_soak.test DEPENDENCIES test_nodelet_soak wide_baseline_stereo_nodelet)
  # Alone, so its latency and drop figures are not the other tests' load.
  set_tests_properties(_ctest_wide_baseline_stereo_rostest_test_nodelet_soak.test PROPERTIES RUN_SERIAL TRUE)
  add_rostest(test/nodelet_soak_multithreaded.test DEPENDENCIES test_nodelet_soak wide_baseline_stereo_nodelet)
  set_tests_properties(_ctest_wide_baseline_stereo_rostest_test_nodelet_soak_multithreaded.test
                       PROPERTIES RUN_SERIAL TRUE)
  add_rostest(test/nodelet_reload.test DEPENDENCIES test_nodelet_reload wide_baseline_stereo_nodelet)
endif()
