#include <gtest/gtest.h>

#include "core/formats/marker_csv.h"
