cmake_minimum_required(VERSION 3.8)
project(klfd_description)

find_package(ament_cmake REQUIRED)

install(DIRECTORY meshes urdf DESTINATION share/${PROJECT_NAME})

ament_package()
