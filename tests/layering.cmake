# Fails when a lower layer includes a higher one (DESIGN.md, "Layers").
set(rules
  "core|#include \"(api|storage|server)/|core/ is the pure engine"
  "core|#include <(nlohmann|httplib|sqlite3|CLI)|core/ depends on Eigen only"
  "api|#include \"server/|api/ must not know the server"
  "api|#include <(httplib|sqlite3)|transport and database types stay in server/ and storage/"
  "storage|#include \"(api|server)/|storage/ sits below api/"
  "storage|#include <httplib|httplib types appear only in server/")
set(failures "")
foreach(rule IN LISTS rules)
  string(REPLACE "|" ";" parts "${rule}")
  list(GET parts 0 layer)
  list(GET parts -1 why)
  string(REGEX REPLACE "^[^|]*\\|(.*)\\|[^|]*$" "\\1" pattern "${rule}")
  file(GLOB_RECURSE files "${SOURCE_DIR}/${layer}/*.h" "${SOURCE_DIR}/${layer}/*.cc")
  foreach(file IN LISTS files)
    file(STRINGS "${file}" lines REGEX "${pattern}")
    foreach(line IN LISTS lines)
      string(APPEND failures "${file}: ${line} (${why})\n")
    endforeach()
  endforeach()
endforeach()
if(failures)
  message(FATAL_ERROR "layering violations:\n${failures}")
endif()
message(STATUS "layering: no violations")
