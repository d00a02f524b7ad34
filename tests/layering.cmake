# Fails when a lower layer includes a higher one (DESIGN.md, "Layers").
set(rules
  "core|#include \"(formats|eval|storage|service|api|server)/|core/ is the pure engine"
  "core|#include <(nlohmann|httplib|sqlite3|libpq|postgresql|CLI)|core/ depends on Eigen only"
  "formats|#include \"(eval|storage|service|api|server)/|formats/ turns bytes into samples and knows only core/"
  "formats|#include <(httplib|sqlite3|libpq|postgresql|CLI)|formats/ knows no transport, database or command line"
  "eval|#include \"(storage|service|api|server)/|eval/ scores recordings and knows only core/ and formats/"
  "eval|#include <(httplib|sqlite3|libpq|postgresql)|eval/ knows no transport or database"
  "storage|#include \"(formats|eval|service|api|server)/|storage/ sits below the service and knows only core/"
  "storage|#include <httplib|httplib types appear only in server/"
  "service|#include \"(eval|api|server)/|service/ knows no HTTP and no server"
  "service|#include <(httplib|sqlite3|libpq|postgresql)|transport and database types stay in server/ and storage/"
  "api|#include \"(eval|server)/|api/ is the HTTP boundary and must not know the server"
  "api|#include <(httplib|sqlite3|libpq|postgresql)|transport and database types stay in server/ and storage/")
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
