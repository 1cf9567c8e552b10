// Internal to src/server: the handlers of the room messages (docs/protocol.md, "Rooms"), beside
// those of handlers.cpp, and what each needs of a signed token.
#pragma once

#include "protocol/messages.h"
#include "server/request.h"

namespace lf::server {

void handle(Connection& c, const Request& r, const protocol::CreateRoom& m);
void handle(Connection& c, const Request& r, const protocol::JoinRoom& m);
void handle(Connection& c, const Request& r, const protocol::MoveRoom& m);
void handle(Connection& c, const Request& r, const protocol::LeaveRoom& m);

// Creating a room and joining one to control it need `control`; a member that wants frames
// needs `render`, one that wants the views alone `read`. The dataset of a room joined by its
// name is checked by the handler, once the room is found.
Need need_of(const protocol::CreateRoom& m);
Need need_of(const protocol::JoinRoom& m);
Need need_of(const protocol::MoveRoom& m);
Need need_of(const protocol::LeaveRoom& m);

}  // namespace lf::server
