lf_add_program(lfloadgen SOURCES main.cpp report.cpp room_run.cpp run.cpp
  DEPS lf::cli lf::client lf::codec lf::auth)
target_include_directories(lfloadgen PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
