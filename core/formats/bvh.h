#ifndef MESHSTEER_CORE_FORMATS_BVH_H_
#define MESHSTEER_CORE_FORMATS_BVH_H_

#include "core/marker_trajectories.h"

#endif  // MESHSTEER_CORE_FORMATS_BVH_H_
