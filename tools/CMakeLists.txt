add_executable(shards shards.cc)
target_link_libraries(shards PRIVATE poce_interop CLI11::CLI11)

add_executable(calibrate_tasks calibrate_tasks.cc)
target_link_libraries(calibrate_tasks PRIVATE poce_collector CLI11::CLI11)

add_executable(render_episode render_episode.cc)
target_link_libraries(render_episode PRIVATE poce_trainer CLI11::CLI11)

# `report` and `sweep` beside the other tools: tools/NAME.py (standard-library Python) under its name.
foreach(tool report sweep)
  file(COPY_FILE ${CMAKE_CURRENT_SOURCE_DIR}/${tool}.py ${CMAKE_CURRENT_BINARY_DIR}/${tool} ONLY_IF_DIFFERENT)
  file(CHMOD ${CMAKE_CURRENT_BINARY_DIR}/${tool} PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${tool}.py)
endforeach()
