// lfbench's subcommands.
#pragma once

namespace lf::lfbench {

int render(int argc, const char* const* argv);
int server(int argc, const char* const* argv);

}  // namespace lf::lfbench
