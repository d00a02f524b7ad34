#pragma once
// A deliberate layering violation: tests/CMakeLists.txt runs tests/layering.cmake on this folder
// and expects it to fail, so the check is known to catch a formats/ file that includes api/.
#include "api/router.h"
