# The Bullet safety tasks behind one Task interface.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)

add_library(poce_envs STATIC
  task.cc
  rollout.cc
  bullet_world.cc
  goal_task.cc
  point_robot.cc
  car_robot.cc
  ant_velocity.cc
  scripted.cc
  render_svg.cc
  vector_env.cc)
target_include_directories(poce_envs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(poce_envs PUBLIC PkgConfig::BULLET poce_task_specs poce_shared)
# Bullet's headers are not warning-clean.
target_compile_options(poce_envs PRIVATE -Wno-unused-parameter -Wno-unused-variable)
