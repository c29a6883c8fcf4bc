# The tasks' fixed configuration without the physics (for tools that only handle headers).
add_library(poce_task_specs STATIC task_specs.cc)
target_include_directories(poce_task_specs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_task_specs PUBLIC poce_shared)
