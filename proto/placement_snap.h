// Snapping the coarse vertex positions of a progressive mesh to the lattice that VSPL
// encoding 2 codes cheaply (PROTOCOL.md 3.6.5): the position of vs before each split becomes
// the nearest point of the form segment_point(vs after, vt, j) + k * step, step =
// offset_step(vt - vs after). Only the coarser levels of detail move, each coarse vertex by at
// most step / 2 per axis (about 1/20 of its edge); the finest mesh, the connectivity and the
// errors stay as built. It costs accuracy where coarse vertices sit exactly on planes and
// creases (CAD models such as fandisk: up to 8x the RMS at mid LODs), little on scans (bunny:
// 10-20 %); bench/RESULTS.md. Moving the vertex only along the surface normal's tangent plane
// was tried and was worse (creases).
#pragma once

#include "common/pm.h"

namespace pm {

// Snaps pm in place, finest split first (each split's own vs and vt positions are final by
// then, and the position it moves belongs to an earlier split or the base). A position that
// would leave the grid, or whose nearest segment point would change, stays as it is. Call it
// before the base is encoded (it moves base positions too). Expects validate_pm(pm) to hold.
void snap_placements(ProgressiveMesh& pm);

}  // namespace pm
