#include "core/formats/trc.h"
