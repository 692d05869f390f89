# uno-perception: AprilTag detection + planar pose, Zenoh through an embedded eclipse-zenoh Python.
#
#   core library  uno_perception_core  (libapriltag, OpenCV core/imgproc/calib3d; no Python)
#   executable    uno-perception       (core + src/zenoh_transport.cpp, the only Python-aware code)
#   ctest         perception_unit_*    (core only: synthetic renders, no Zenoh, no Python)
#   tool          perception_contract  (prints include/unoperception/contract.hpp as JSON; compared with
#                                       protocol.py by tests/perception/test_contract_header.py)

find_package(PkgConfig REQUIRED)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
# The image_u8_* helpers live in libapriltag-utils, which apriltag.pc does not list.
find_library(APRILTAG_UTILS_LIB NAMES apriltag-utils)

# OpenCV: Debian's split packages (core/imgproc/calib3d) ship neither OpenCVConfig.cmake nor opencv4.pc
# (those come with the libopencv-dev meta-package), so fall back to plain find_path/find_library.
find_package(OpenCV QUIET COMPONENTS core imgproc calib3d)
if(OpenCV_FOUND)
  set(UNOP_OPENCV_INCLUDE ${OpenCV_INCLUDE_DIRS})
  set(UNOP_OPENCV_LIBS opencv_core opencv_imgproc opencv_calib3d)
else()
  find_path(UNOP_OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  set(UNOP_OPENCV_LIBS)
  foreach(m core imgproc calib3d)
    find_library(UNOP_OPENCV_${m} NAMES opencv_${m} REQUIRED)
    list(APPEND UNOP_OPENCV_LIBS ${UNOP_OPENCV_${m}})
  endforeach()
endif()

find_package(Threads REQUIRED)
# Debian's nlohmann-json3-dev (header only)
find_package(nlohmann_json 3.10 REQUIRED)

add_library(uno_perception_core STATIC
  src/json.cpp
  src/camera.cpp
  src/tags.cpp
  src/detector.cpp
  src/pipeline.cpp
  src/synthetic.cpp
)
target_include_directories(uno_perception_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${UNOP_OPENCV_INCLUDE})
target_link_libraries(uno_perception_core PUBLIC PkgConfig::APRILTAG ${APRILTAG_UTILS_LIB} ${UNOP_OPENCV_LIBS}
                      Threads::Threads nlohmann_json::nlohmann_json)
target_compile_options(uno_perception_core PRIVATE -Wall -Wextra)
set_target_properties(uno_perception_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- the executable: embeds CPython (pybind11) to use the eclipse-zenoh package of the venv --------
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Embed)
find_package(pybind11 CONFIG QUIET)
if(TARGET pybind11::headers)
  set(UNOP_PYBIND11 pybind11::headers)
else()
  find_path(UNOP_PYBIND11_INCLUDE pybind11/embed.h REQUIRED)
  set(UNOP_PYBIND11)
endif()

# The embedded interpreter does not see the venv by itself: compile in its site-packages (purelib of
# Python3_EXECUTABLE). Override at run time with UNOPUSH_PYTHONPATH or --pythonpath.
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
  OUTPUT_VARIABLE UNOP_SITE_PACKAGES OUTPUT_STRIP_TRAILING_WHITESPACE)
message(STATUS "uno-perception: Python ${Python3_VERSION} (${Python3_EXECUTABLE}), site-packages ${UNOP_SITE_PACKAGES}")

execute_process(
  COMMAND git -C ${CMAKE_CURRENT_SOURCE_DIR} describe --always --dirty
  OUTPUT_VARIABLE UNOP_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT UNOP_GIT)
  set(UNOP_GIT "unknown")
endif()

add_executable(uno-perception src/main.cpp src/zenoh_transport.cpp)
target_include_directories(uno-perception PRIVATE ${UNOP_PYBIND11_INCLUDE})
target_compile_definitions(uno-perception PRIVATE
  UNOP_SITE_PACKAGES="${UNOP_SITE_PACKAGES}"
  UNOP_VERSION="0.1.0+${UNOP_GIT}")
target_link_libraries(uno-perception PRIVATE uno_perception_core Python3::Python ${UNOP_PYBIND11})
# pybind11 wants hidden visibility for its internals
set_target_properties(uno-perception PROPERTIES CXX_VISIBILITY_PRESET hidden)
target_compile_options(uno-perception PRIVATE -Wall -Wextra)

# --- the contract dump (header only: contract.hpp + nlohmann) ------------------------------------------
add_executable(perception_contract tools/print_contract.cpp)
target_include_directories(perception_contract PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(perception_contract PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(perception_contract PRIVATE -Wall -Wextra)

# --- ctest ---------------------------------------------------------------------------------------
add_executable(perception_unit tests/test_perception.cpp)
target_link_libraries(perception_unit PRIVATE uno_perception_core)
foreach(t corner_order synthetic_accuracy synthetic_distortion no_tag camera_info_rejected
          image_header outlier_gate tag_offset json tags_config contract_required)
  add_test(NAME perception_unit_${t} COMMAND perception_unit ${t})
  set_tests_properties(perception_unit_${t} PROPERTIES TIMEOUT 120)
endforeach()
