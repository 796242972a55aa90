# libORB_SLAM2 (viewer compiled out) and the harness driver, with exactly ORB-SLAM2's flags:
# -O3 -std=c++11 -DCOMPILEDWITHC11, with the image's portable -march baseline instead of upstream's native (the
# bundled DBoW2 and g2o are built with the same -std and -march).
cmake_minimum_required(VERSION 3.16)
project(harness_orbslam2 CXX)
set(CMAKE_BUILD_TYPE Release)
set(CMAKE_CXX_FLAGS_RELEASE "")
set(HARNESS_MARCH "x86-64-v2" CACHE STRING "-march baseline shared with DBoW2, g2o and the driver")
set(CMAKE_CXX_FLAGS "-Wall -O3 -march=${HARNESS_MARCH} -std=c++11")
set(ORB_ROOT "/src/ORB_SLAM2" CACHE PATH "ORB-SLAM2 source tree")

find_package(OpenCV 4 REQUIRED)
find_package(Eigen3 3.1.0 REQUIRED NO_MODULE)

file(GLOB ORB_SRC ${ORB_ROOT}/src/*.cc)
list(FILTER ORB_SRC EXCLUDE REGEX "/(Viewer|MapDrawer)\\.cc$")
add_library(ORB_SLAM2 SHARED ${ORB_SRC} ${CMAKE_CURRENT_SOURCE_DIR}/nodraw.cc)
target_compile_definitions(ORB_SLAM2 PUBLIC ORB_SLAM2_NO_VIEWER COMPILEDWITHC11)
target_include_directories(ORB_SLAM2 PUBLIC ${ORB_ROOT} ${ORB_ROOT}/include ${OpenCV_INCLUDE_DIRS})
target_link_libraries(ORB_SLAM2 PUBLIC ${OpenCV_LIBS} Eigen3::Eigen
    ${ORB_ROOT}/Thirdparty/DBoW2/lib/libDBoW2.so ${ORB_ROOT}/Thirdparty/g2o/lib/libg2o.so pthread)

add_executable(harness-orbslam2-driver ${CMAKE_CURRENT_SOURCE_DIR}/driver.cc)
target_include_directories(harness-orbslam2-driver PRIVATE /src/harness/common)
target_link_libraries(harness-orbslam2-driver PRIVATE ORB_SLAM2)
set_target_properties(harness-orbslam2-driver ORB_SLAM2 PROPERTIES INSTALL_RPATH /usr/local/lib)
install(TARGETS harness-orbslam2-driver RUNTIME DESTINATION bin)
install(TARGETS ORB_SLAM2 LIBRARY DESTINATION lib)
install(FILES ${ORB_ROOT}/Thirdparty/DBoW2/lib/libDBoW2.so ${ORB_ROOT}/Thirdparty/g2o/lib/libg2o.so DESTINATION lib)
