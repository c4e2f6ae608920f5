# capture-sim run --mcap on one scenario, then the npm reader (check.mjs) on the file; a second run gives
# the same bytes; an unwritable --mcap is refused before the run, naming the flag.
#   -DSIM=capture-sim -DNODE=node -DCHECK=check.mjs -DSCENARIO=file.json -DKIND=planar|spatial -DWORK=dir
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
foreach(d a b)
  execute_process(COMMAND ${SIM} run ${SCENARIO} --out ${WORK}/${d} --mcap ${WORK}/${d}.mcap
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${out}${err}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "capture-sim run --mcap failed (${rc})")
  endif()
endforeach()
file(SHA256 ${WORK}/a.mcap ha)
file(SHA256 ${WORK}/b.mcap hb)
if(NOT ha STREQUAL hb)
  message(FATAL_ERROR "the MCAP files of two identical runs differ")
endif()
execute_process(COMMAND ${NODE} ${CHECK} ${WORK}/a.mcap ${WORK}/a/trajectory.csv ${KIND}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "${out}${err}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check.mjs: the npm MCAP reader found problems (${rc})")
endif()
if(KIND STREQUAL "planar")
  # The judge judges: one flipped bit in the middle of the file (message data in the chunk) must fail it.
  execute_process(COMMAND ${NODE} -e "const fs = require('fs'); const b = fs.readFileSync(process.argv[1]); \
b[b.length >> 1] ^= 0x40; fs.writeFileSync(process.argv[2], b);" ${WORK}/a.mcap ${WORK}/corrupt.mcap RESULT_VARIABLE rc)
  execute_process(COMMAND ${NODE} ${CHECK} ${WORK}/corrupt.mcap ${WORK}/a/trajectory.csv ${KIND}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT err MATCHES "CRC")
    message(FATAL_ERROR "check.mjs passed a file with a flipped bit (${rc}): ${out}${err}")
  endif()
  execute_process(COMMAND ${SIM} run ${SCENARIO} --out ${WORK}/c --mcap ${WORK}/no/such/folder/c.mcap
                  RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 1 OR NOT err MATCHES "--mcap .*/no/such/folder/c.mcap: the folder .* does not exist" OR EXISTS ${WORK}/c)
    message(FATAL_ERROR "an unwritable --mcap: rc ${rc}, '${err}' (expected 1, a message naming --mcap, no run)")
  endif()
endif()
