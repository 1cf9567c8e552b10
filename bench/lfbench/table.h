// A benchmark table: named columns and rows of formatted cells, printed for a person (aligned
// columns) and written for programs (CSV, atomically).
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

namespace lf::bench {

class Table {
 public:
  Table(std::string title, std::vector<std::string> columns);

  const std::string& title() const { return title_; }
  const std::vector<std::string>& columns() const { return columns_; }
  const std::vector<std::vector<std::string>>& rows() const { return rows_; }

  // Throws lf::Error unless the row has one cell per column.
  void add_row(std::vector<std::string> cells);

  void print(std::ostream& out) const;
  // RFC 4180 CSV: a header line, then one line per row; cells with commas or quotes are quoted.
  std::string csv() const;
  void write_csv(const std::filesystem::path& path) const;

 private:
  std::string title_;
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> rows_;
};

// Fixed-point formatting for cells: `digits` after the point; NaN and infinities as "nan", "inf".
std::string fixed(double value, int digits);

}  // namespace lf::bench
