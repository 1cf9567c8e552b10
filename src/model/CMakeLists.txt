lf_add_library(model SOURCES cost_model.cpp)
