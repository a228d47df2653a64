# The const-state compile-fail test (issue 25 item 1): every snippet here except control.cpp must
# fail to compile with a diagnostic naming the reason, and control.cpp must compile with the same
# compiler, flags and include paths.  Run by ctest (tests/core/CMakeLists.txt):
#   cmake -DCXX=... -DINCLUDES="a;b" -DDIR=... -P check.cmake
set(flags -std=c++17 -fsyntax-only -DBOOST_DLL_USE_STD_FS)
foreach(i ${INCLUDES})
  list(APPEND flags "-I${i}")
endforeach()

function(compile snippet ok_var out_var)
  execute_process(COMMAND ${CXX} ${flags} ${DIR}/${snippet} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0)
    set(${ok_var} TRUE PARENT_SCOPE)
  else()
    set(${ok_var} FALSE PARENT_SCOPE)
  endif()
  set(${out_var} "${out}${err}" PARENT_SCOPE)
endfunction()

compile(control.cpp ok out)
if(NOT ok)
  message(FATAL_ERROR "control.cpp (what a plugin may do) does not compile, so the test proves nothing:\n${out}")
endif()
message(STATUS "control.cpp compiles")

# snippet | what the diagnostic must mention (gcc | clang wording)
set(cases
  "set_index.cpp|setIndex"
  "set_quat.cpp|setQuat"
  "set_quat_with_key.cpp|discards qualifiers|not marked const|const dvio::RotationVar"
  "make_key.cpp|private"
  "clone_boxplus.cpp|discards qualifiers|not marked const|const dvio::PoseVar"
  "calibration_boxplus.cpp|discards qualifiers|not marked const|const dvio::Variable"
  "kernel_state.cpp|discards qualifiers|not marked const|const dvio::State")
set(failed "")
foreach(c ${cases})
  string(REPLACE "|" ";" parts "${c}")
  list(GET parts 0 snippet)
  list(REMOVE_AT parts 0)
  string(REPLACE ";" "|" pattern "${parts}")
  compile(${snippet} ok out)
  if(ok)
    string(APPEND failed "${snippet} compiles, but must not\n")
  elseif(NOT out MATCHES "${pattern}")
    string(APPEND failed "${snippet} fails, but not for the expected reason (${pattern}):\n${out}\n")
  else()
    message(STATUS "${snippet} does not compile, as required (${pattern})")
  endif()
endforeach()
if(failed)
  message(FATAL_ERROR "${failed}")
endif()
