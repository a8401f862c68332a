// Which LOD `pmstream-client decode` writes for --faces, --vertices or --error. The logic lives
// in client/lib/lod_select.h (shared with the streaming client); these names keep the CLI's.
#pragma once

#include "client/lib/lod_select.h"

namespace pm::cli {

using pm::choose_lod;
using pm::LodChoice;
using pm::lod_error_model;
using pm::LodTarget;

}  // namespace pm::cli
