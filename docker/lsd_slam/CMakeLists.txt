# liblsdslam (the ROS-free core of lsd_slam_core) and the harness driver, with LSD-SLAM's own flags
# (-O3 -DENABLE_SSE -msse3 -msse4.1 -std=c++0x) and the image's portable -march instead of upstream's native: g2o,
# LSD-SLAM and the driver must agree on Eigen's alignment (with native on an AVX-512 host LSD-SLAM aligns to 64
# bytes and g2o to 16, and Eigen aborts with "data is not aligned" in the first frames).
# g2o 20160424_git is built in /src/g2o first (only the libraries LSD-SLAM links); its libraries go to /usr/local/lib.
cmake_minimum_required(VERSION 3.16)
project(harness_lsd_slam CXX)
set(CMAKE_BUILD_TYPE Release)
set(CMAKE_CXX_FLAGS_RELEASE "")
set(HARNESS_MARCH "x86-64-v2" CACHE STRING "-march baseline shared with g2o and the driver")
set(CMAKE_CXX_FLAGS "-O3 -DENABLE_SSE -msse3 -msse4.1 -march=${HARNESS_MARCH} -std=c++0x")
set(LSD_ROOT "/src/lsd_slam/lsd_slam_core" CACHE PATH "lsd_slam_core source tree")
set(G2O_ROOT "/src/g2o" CACHE PATH "g2o source tree, built in G2O_ROOT/build with libraries in G2O_ROOT/lib")

find_package(OpenCV 4 REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Boost REQUIRED COMPONENTS thread system)

file(GLOB_RECURSE LSD_SRC ${LSD_ROOT}/src/*.cpp)
# no ROS: drop the ROS wrappers and the ROS mains; keep the OpenCV display code. The bundled Sophus is header-only
# here (its sophus/*.cpp are test programs, each with a main).
list(FILTER LSD_SRC EXCLUDE REGEX "/IOWrapper/ROS/|/main_[^/]*\\.cpp$")

set(G2O_LIBS g2o_core g2o_stuff g2o_solver_csparse g2o_csparse_extension g2o_types_sim3 g2o_types_sba
    g2o_types_slam3d)
add_library(lsdslam SHARED ${LSD_SRC})
target_include_directories(lsdslam PUBLIC ${LSD_ROOT}/src ${LSD_ROOT}/thirdparty/Sophus ${G2O_ROOT}
    ${G2O_ROOT}/build /usr/include/suitesparse ${G2O_ROOT}/g2o/solvers/csparse ${OpenCV_INCLUDE_DIRS})
target_link_directories(lsdslam PUBLIC ${G2O_ROOT}/lib)
target_link_libraries(lsdslam PUBLIC ${OpenCV_LIBS} Eigen3::Eigen Boost::thread Boost::system ${G2O_LIBS}
    cxsparse pthread)

add_executable(harness-lsd_slam-driver ${CMAKE_CURRENT_SOURCE_DIR}/driver.cpp)
target_include_directories(harness-lsd_slam-driver PRIVATE /src/harness/common)
target_link_libraries(harness-lsd_slam-driver PRIVATE lsdslam)
set_target_properties(harness-lsd_slam-driver lsdslam PROPERTIES INSTALL_RPATH /usr/local/lib)
install(TARGETS harness-lsd_slam-driver RUNTIME DESTINATION bin)
install(TARGETS lsdslam LIBRARY DESTINATION lib)
