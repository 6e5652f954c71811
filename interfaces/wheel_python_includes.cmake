# Injected into each interface build by build.py (CMAKE_PROJECT_INCLUDE), never installed.
#
# The PyPI ROS wheels' share/<pkg>/cmake/export_<pkg>__rosidl_generator_pyExport.cmake give
# their imported targets the Python and numpy include directories of the machine that built the
# wheels (/opt/python/cp311-cp311/...). CMake refuses an imported target whose include directory
# does not exist, so at the end of the configure step this rewrites, in this build only, those
# targets' INTERFACE_INCLUDE_DIRECTORIES to the Python and numpy includes of the interpreter the
# build runs with (TP_PYTHON_INCLUDE, TP_NUMPY_INCLUDE). The installed wheel files stay as they
# are.
function(tp_fix_wheel_python_includes)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    if(_target MATCHES "__rosidl_generator_py$")
      get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
      if(_dirs AND NOT _dirs STREQUAL "_dirs-NOTFOUND")
        set(_fixed "")
        foreach(_dir IN LISTS _dirs)
          if(EXISTS "${_dir}")
            list(APPEND _fixed "${_dir}")
          elseif(_dir MATCHES "numpy")
            list(APPEND _fixed "${TP_NUMPY_INCLUDE}")
          else()
            list(APPEND _fixed "${TP_PYTHON_INCLUDE}")
          endif()
        endforeach()
        list(REMOVE_DUPLICATES _fixed)
        set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
      endif()
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL tp_fix_wheel_python_includes)
