#pragma once

// cpp-httplib for the tests' clients. Eigen must come first: glibc's <resolv.h>, which httplib
// includes, defines _res as a macro, and Eigen's headers use _res as a parameter name.
// clang-format off
#include <Eigen/Core>
#include <httplib.h>
// clang-format on
