# liblsdslam (the ROS-free core of lsd_slam_core) and the harness driver, with LSD-SLAM's own flags:
# -O3 -DENABLE_SSE -msse3 -msse4.1 -march=native -std=c++0x. g2o 20160424_git is installed in /usr/local first.
cmake_minimum_required(VERSION 3.16)
project(harness_lsd_slam CXX)
set(CMAKE_BUILD_TYPE Release)
set(CMAKE_CXX_FLAGS_RELEASE "")
set(CMAKE_CXX_FLAGS "-O3 -DENABLE_SSE -msse3 -msse4.1 -march=native -std=c++0x")
set(LSD_ROOT "/src/lsd_slam/lsd_slam_core" CACHE PATH "lsd_slam_core source tree")

find_package(OpenCV 4 REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED COMPONENTS thread system)

file(GLOB_RECURSE LSD_SRC ${LSD_ROOT}/src/*.cpp)
# no ROS: drop the ROS wrappers, the ROS mains and the live wrapper's ROS input; keep the OpenCV display code
list(FILTER LSD_SRC EXCLUDE REGEX "/IOWrapper/ROS/|/main_[^/]*\\.cpp$|/IOWrapper/OpenCV/ImageDisplay_OpenCV\\.cpp$")
list(APPEND LSD_SRC ${LSD_ROOT}/src/IOWrapper/OpenCV/ImageDisplay_OpenCV.cpp)
file(GLOB SOPHUS_SRC ${LSD_ROOT}/thirdparty/Sophus/sophus/*.cpp)

add_library(lsdslam SHARED ${LSD_SRC} ${SOPHUS_SRC})
target_include_directories(lsdslam PUBLIC ${LSD_ROOT}/src ${LSD_ROOT}/thirdparty/Sophus /usr/local/include
    /usr/include/suitesparse /usr/local/include/g2o/solvers/csparse ${OpenCV_INCLUDE_DIRS})
target_link_libraries(lsdslam PUBLIC ${OpenCV_LIBS} Eigen3::Eigen Boost::thread Boost::system
    -L/usr/local/lib g2o_core g2o_stuff g2o_solver_csparse g2o_csparse_extension g2o_types_sim3 g2o_types_sba
    cxsparse pthread)

add_executable(harness-lsd_slam-driver ${CMAKE_CURRENT_SOURCE_DIR}/driver.cpp)
target_include_directories(harness-lsd_slam-driver PRIVATE /src/harness/common)
target_link_libraries(harness-lsd_slam-driver PRIVATE lsdslam)
set_target_properties(harness-lsd_slam-driver lsdslam PROPERTIES INSTALL_RPATH /usr/local/lib)
install(TARGETS harness-lsd_slam-driver RUNTIME DESTINATION bin)
install(TARGETS lsdslam LIBRARY DESTINATION lib)
