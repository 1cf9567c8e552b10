// Internal to src/server: the protocol's request logic, one handler per request message, over a
// Connection and knowing nothing of sockets: every transport hands its frames to handle_frame.
#pragma once

#include <chrono>
#include <span>

#include "protocol/messages.h"

namespace lf::server {

class Connection;

// Decodes one frame from the client and answers it: at once (metadata, pongs, stored images
// and tiles), through the loop's work queue (renders, cut or transcoded images), or by starting
// a dataset stream. `arrival` is when the frame's last byte was read.
void handle_frame(Connection& connection, const protocol::FrameHeader& header,
                  std::span<const std::uint8_t> payload,
                  std::chrono::steady_clock::time_point arrival);

// Tops the connection's reply queue up with the next parts of its dataset stream (the writer
// calls it as the queue drains).
void pump_stream(Connection& connection);

}  // namespace lf::server
