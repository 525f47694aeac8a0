# libFuzzer harnesses for the parsers (clang only; scripts/fuzz builds and runs them):
#   fuzz_pfm, fuzz_calib, fuzz_camera_yaml, fuzz_dataset_layout, fuzz_image_conversion
cmake_minimum_required(VERSION 3.10)
project(wide_baseline_stereo_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzzers need clang++ (CXX=clang++)")
endif()
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(Eigen3 REQUIRED)
get_filename_component(REPO ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
add_compile_options(-O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
add_link_options(-fsanitize=fuzzer,address,undefined)
include_directories(${REPO}/include ${REPO}/src/ros)
include_directories(SYSTEM ${OpenCV_INCLUDE_DIRS})

# Only the parsing code, instrumented: the dataset readers and the message conversions.
add_library(fuzzed_parsers STATIC ${REPO}/src/core/scoring/dataset_io.cpp ${REPO}/src/ros/image_conversions.cpp)
target_link_libraries(fuzzed_parsers ${OpenCV_LIBS} Eigen3::Eigen cv_bridge rostime roscpp_serialization cpp_common
  camera_calibration_parsers)

foreach(harness fuzz_pfm fuzz_calib fuzz_camera_yaml fuzz_dataset_layout fuzz_image_conversion)
  add_executable(${harness} ${harness}.cpp)
  target_link_libraries(${harness} fuzzed_parsers)
endforeach()
