// The plot of table 1: ms per frame against PSNR, one line per scheme (and instruction set level,
// when the table has several) through its output sizes, drawn by gnuplot from the CSV with a
// generated script (kept beside the plot, so it can be re-run or edited).
#include <cstdlib>
#include <set>
#include <utility>

#include "common/file_io.h"
#include "lfbench/render_bench.h"

namespace lf::bench {

std::string plot_runtime(const RenderBenchSettings& settings, const Table& runtime) {
  const std::filesystem::path script = settings.out_dir / "runtime.gp";
  const std::filesystem::path image = settings.out_dir / "runtime.png";
  // The lines: (scheme, level) pairs in the table's order; the level is its last column.
  const std::size_t level_column = runtime.columns().size() - 1;
  std::set<std::pair<std::string, std::string>> seen;
  std::vector<std::pair<std::string, std::string>> lines;
  std::set<std::string> levels;
  for (const auto& row : runtime.rows()) {
    if (seen.insert({row[0], row[level_column]}).second)
      lines.push_back({row[0], row[level_column]});
    levels.insert(row[level_column]);
  }
  // gnuplot's single-quoted strings double their quotes.
  std::string title;
  for (const char c : runtime.title()) title += c == '\'' ? std::string("''") : std::string(1, c);
  std::string text =
      "# ms per frame against PSNR per scheme and output size, from runtime.csv (lfbench render).\n"
      "set terminal pngcairo size 960,640 font ',11'\n"
      "set output '" +
      image.filename().string() +
      "'\n"
      "set datafile separator ','\n"
      "set title '" +
      title +
      "' noenhanced font ',10'\n"
      "set xlabel 'ms per frame, median (log scale)'\n"
      "set ylabel 'PSNR against the ray-traced ground truth, dB'\n"
      "set logscale x\n"
      "set grid\n"
      "set key bottom right\n"
      "plot ";
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto& [scheme, level] = lines[i];
    const std::string select = "(strcol(1) eq '" + scheme + "' && strcol(" +
                               std::to_string(level_column + 1) + ") eq '" + level +
                               "' ? $5 : 1/0)";
    const std::string name = levels.size() > 1 ? scheme + " " + level : scheme;
    text += std::string(i > 0 ? ", \\\n     " : "") + "'runtime.csv' skip 1 using " + select +
            ":8 with linespoints linewidth 2 pointtype 7 title '" + name + "'";
    text += ", \\\n     'runtime.csv' skip 1 using " + select +
            ":8:(sprintf('%d', $2)) with labels offset 1.5,0.6 "
            "font ',8' notitle";
  }
  text += "\n";
  write_file_atomic(script, text);
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    return "plot: skipped, gnuplot is not installed (the script is " + script.string() + ")";
  }
  const std::string command = "cd '" + settings.out_dir.string() + "' && gnuplot runtime.gp 2>&1";
  if (std::system(command.c_str()) != 0) return "plot: gnuplot failed on " + script.string();
  return "plot: " + image.string();
}

}  // namespace lf::bench
