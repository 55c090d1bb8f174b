#include "core/formats/marker_io.h"
