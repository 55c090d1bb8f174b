#include <gtest/gtest.h>

#include "core/formats/trc.h"
