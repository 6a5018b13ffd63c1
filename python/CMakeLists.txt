# The Python module (docs/python.md): `grainfork` as a package directory
#   build/python/grainfork/__init__.py    (python/grainfork/__init__.py)
#   build/python/grainfork/_core.*.so     (the bindings, python/module.cpp)
# so that PYTHONPATH=build/python python3 -c 'import grainfork' works from the build tree.
pybind11_add_module(grainfork_python MODULE NO_EXTRAS module.cpp)
set_target_properties(grainfork_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/grainfork)
target_link_libraries(grainfork_python PRIVATE
  grainfork_run_analysis grainfork_branches grainfork_run grainfork_analysis grainfork_snapshot
  grainfork_io grainfork_engine Python3::NumPy nlohmann_json::nlohmann_json)
# NO_EXTRAS: without pybind11's LTO and strip; the module's code is built like the CLI's.
configure_file(grainfork/__init__.py ${CMAKE_BINARY_DIR}/python/grainfork/__init__.py COPYONLY)

# cmake --install: into GRAINFORK_PYTHON_INSTALL_DIR (relative to the prefix), by default the
# interpreter's site-packages for that prefix (lib/python3.X/site-packages).
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c
    "import sysconfig; print(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': '', 'base': ''}).lstrip('/'))"
  OUTPUT_VARIABLE _gf_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(GRAINFORK_PYTHON_INSTALL_DIR "${_gf_site}" CACHE STRING
    "where cmake --install puts the grainfork package (relative to CMAKE_INSTALL_PREFIX)")
install(TARGETS grainfork_python LIBRARY DESTINATION ${GRAINFORK_PYTHON_INSTALL_DIR}/grainfork)
install(FILES grainfork/__init__.py DESTINATION ${GRAINFORK_PYTHON_INSTALL_DIR}/grainfork)
# The tests (python/tests) are added by the top-level CMakeLists.txt after enable_testing().
