#include "core/formats/c3d.h"
