#include "core/formats/marker_csv.h"
