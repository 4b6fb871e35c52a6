// Project version, set by CMake (FGMCAL_VERSION definition) with a fallback.
#pragma once
#ifndef FGMCAL_VERSION
#define FGMCAL_VERSION "0.1.0"
#endif
