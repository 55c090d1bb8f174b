#include <gtest/gtest.h>

#include "core/formats/c3d.h"
