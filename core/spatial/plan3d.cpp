// The parametric capture method in 3D: see plan3d.h. (Issue 16: to be written.)
#include "core/spatial/plan3d.h"
