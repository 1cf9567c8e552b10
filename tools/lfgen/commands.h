// lfgen's subcommands.
#pragma once

namespace lf::lfgen {

int synth(int argc, const char* const* argv);
int import(int argc, const char* const* argv);
int split(int argc, const char* const* argv);
int depth(int argc, const char* const* argv);

}  // namespace lf::lfgen
