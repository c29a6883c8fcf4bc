# The Python package in the build tree, build/python/poce_bullet: the pure-Python files of
# python/poce_bullet beside the _core extension (PYTHONPATH=build/python). Debian's pybind11
# for Debian's interpreter (/usr/bin/python3, whose numpy and protobuf the package uses).
set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The interpreter the module is built for")
set(PYBIND11_FINDPYTHON ON)
find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)

set(POCE_PYTHON_PACKAGE ${CMAKE_CURRENT_BINARY_DIR}/poce_bullet)
# NO_EXTRAS: no link-time optimisation (GCC 12 warns falsely through it), like the rest of the build.
pybind11_add_module(_core NO_EXTRAS src/module.cc)
target_link_libraries(_core PRIVATE poce_collector)
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${POCE_PYTHON_PACKAGE})

file(GLOB package_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/poce_bullet/*.py)
foreach(source ${package_sources})
  get_filename_component(name ${source} NAME)
  configure_file(${source} ${POCE_PYTHON_PACKAGE}/${name} COPYONLY)
endforeach()
set(POCE_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR} PARENT_SCOPE)
