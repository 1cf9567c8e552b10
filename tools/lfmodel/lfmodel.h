// lfmodel's parts: the subcommands and what they share.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/cost_model.h"

namespace lf::lfmodel {

int calibrate(int argc, const char* const* argv);
int predict(int argc, const char* const* argv);
int compare(int argc, const char* const* argv);
int report(int argc, const char* const* argv);

// Parameters as JSON (lfmodel calibrate's output: {"parameters": {...}, "measured": {...}}).
nlohmann::json to_json(const model::Parameters& p);
model::Parameters read_parameters(const std::string& file);
// The thesis's own testbed (its Table 5.2 and eq. 5.12).
model::Parameters thesis_parameters();

// "a,b,c" of numbers; with `rate`, k, M and G suffixes multiply by 10^3, 10^6, 10^9.
std::vector<double> parse_list(const std::string& text, bool rate);
// Milliseconds of a time in seconds, "inf" for infinity.
std::string fmt_ms(double seconds);
double median(std::vector<double> v);

// One run's frames (a frames.csv of lfloadgen) grouped by model, client count and frame size.
struct Group {
  std::string mode;
  int clients = 0, width = 0, height = 0;
  int scheme = 1;
  int frames = 0, errors = 0;
  double transfer = 0, render = 0, queue = 0, server = 0, total = 0, bytes = 0;  // sums, ms
  double setup = 0, setup_bytes = 0;  // local downloads, sums
  int setups = 0;
  double first_total = 0;  // each client's first frame (frame 0), sum of totals, ms
  int firsts = 0;
  std::map<int, std::pair<double, double>> spans;  // client -> first start, last end (ms)
  std::map<int, int> frames_of;
  double rate() const;  // frames per second per client, mean over clients
};
// Each client's first `warmup_frames` frames are left out (the caches are cold then).
std::vector<Group> read_groups(const std::string& frames_csv, int warmup_frames = 0);

// The model beside one group's measured means (ms).
struct Comparison {
  model::Prediction model;  // seconds
  double transfer_ms = 0, render_ms = 0, queue_ms = 0, total_ms = 0, setup_ms = 0;
  double fps = 0;  // measured, per client
};
// The run as the closed loop it was (each client as fast as it can): the model predicts its
// frame rate too. Remote "render" is the server's time; the bytes on the link are those the run
// moved (its frames' encoding; on-demand, what its path and cache fetched). `client_cores`: the
// cores of the machine that simulated all the clients (0: each client had its own).
Comparison compare_group(const Group& g, const model::Parameters& p, int client_cores = 0);

}  // namespace lf::lfmodel
