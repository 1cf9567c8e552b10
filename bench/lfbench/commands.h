// lfbench's subcommands.
#pragma once

namespace lf::lfbench {

int render(int argc, const char* const* argv);
int server(int argc, const char* const* argv);
// The least server the fetch load can run against (floor_server.cpp), measured by `server`.
int floor_server(int argc, const char* const* argv);
bool floor_server_has_io_uring();

}  // namespace lf::lfbench
