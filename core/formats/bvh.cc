#include "core/formats/bvh.h"
