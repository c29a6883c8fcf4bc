add_executable(shards shards.cc)
target_link_libraries(shards PRIVATE poce_interop CLI11::CLI11)

add_executable(calibrate_tasks calibrate_tasks.cc)
target_link_libraries(calibrate_tasks PRIVATE poce_envs CLI11::CLI11)

add_executable(render_episode render_episode.cc)
target_link_libraries(render_episode PRIVATE poce_envs CLI11::CLI11)
