# ctest rt_loop_smoke (PRESET hardware, kind aof) and rt_loop_smoke_adsc
# (PRESET recommended): a 3.5 s run must exit 0 (tracks within 0.01 rad for
# t >= 3 s: from q1(0) = 0.5 rad the error stays under 0.01 rad from about
# 1.4 s on with the aof (its start-up identification) and 2.5 s on with the
# ADSC (examples/rt/README.md), so a shorter run cannot show tracking; no fault) and
# write both report files naming the preset. No timing assertion. --fifo:
# SCHED_FIFO where permitted (the fallback to SCHED_OTHER is part of what it
# exercises).
file(REMOVE ${OUT}.json ${OUT}.txt)
execute_process(COMMAND ${EXE} --preset ${PRESET} --duration 3.5 --settle 3 --fifo --out ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fj_rt_loop exited with ${rc}")
endif()
foreach(f ${OUT}.json ${OUT}.txt)
  if(NOT EXISTS ${f})
    message(FATAL_ERROR "fj_rt_loop did not write ${f}")
  endif()
endforeach()
file(READ ${OUT}.json js)
foreach(key wakeup_latency_us step_time_us p99_9 "\"tracks\": true" "\"preset\": \"${PRESET}\"")
  string(FIND "${js}" "${key}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "${OUT}.json lacks ${key}")
  endif()
endforeach()
