#include <gtest/gtest.h>

#include "core/formats/bvh.h"
