#include <gtest/gtest.h>

#include "core/formats/marker_io.h"
