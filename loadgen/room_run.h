// Running rooms (docs/protocol.md, "Rooms"): the clients split into rooms of a given size, the
// first K members of each controlling it and replaying the navigation path, the others
// watching. Every member records each view it is shown: the collaboration latency from the
// controller's move to that member's display, and the views it never got (spoiled: a newer one
// replaced them while it was still receiving an older one).
#pragma once

#include "run.h"

namespace lf::loadgen {

struct RoomConfig {
  int controllers = 1;      // per room; more than one: the multiple-controllers policy
  int room_size = 0;        // members per room; 0: every client in one room
  bool views_only = false;  // members want the views alone (they would render themselves)
};

// Runs the rooms; throws lf::Error if the server cannot be reached at all or the configuration
// cannot make a room (more controllers than members).
RunResult run_rooms(const RunConfig& config, const RoomConfig& rooms);

}  // namespace lf::loadgen
