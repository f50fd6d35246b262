# Regenerates the samples into WORK and fails unless each equals the committed file byte for byte.
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
# EMULATOR: how the Windows build runs its programs (Wine), empty on Linux.
separate_arguments(emulator UNIX_COMMAND "${EMULATOR}")
execute_process(COMMAND ${emulator} ${GENERATOR} ${WORK} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "odoru_make_samples failed (${rc})")
endif()
foreach(f dance.bvh dance.vmd natural.bvh happy.bvh)
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${WORK}/${f} ${SOURCE}/${f}
                  RESULT_VARIABLE diff)
  if(NOT diff EQUAL 0)
    message(FATAL_ERROR "samples/${f} differs from what the generator makes now; "
                        "run `cmake --build build --target samples` and commit the result")
  endif()
endforeach()
message(STATUS "samples identical")
