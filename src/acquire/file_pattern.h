// File names of a folder of camera images mapped to grid positions by a pattern: literal text with
// placeholders {row} and {col} (the view's row and column in the grid, integers), or instead
// {index} (the view's number counted row by row, an integer the importer turns into a row and
// column given the grid's shape), and {x} and {y} (the camera's recorded position, decimal
// numbers; both or neither), such as "out_{row}_{col}_{y}_{x}.jpg" for the Stanford light field
// archive or "input_Cam{index}.png" for the HCI benchmark. "{{" and "}}" stand for
// literal braces. A name matches only as a whole; where a placeholder could end in more than one
// place, the longest number that lets the rest match is taken.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace lf {

struct FileNameFields {
  int row = 0;
  int col = 0;
  int index = 0;        // meaningful when the pattern has {index} (then row and col are not)
  double x = 0, y = 0;  // meaningful when the pattern has positions
};

class FileNamePattern {
 public:
  // Throws lf::Error saying what is wrong with the pattern (unknown or repeated placeholder,
  // neither {row} and {col} nor {index}, {index} with {row} or {col}, only one of {x} and {y}, an
  // unbalanced brace).
  explicit FileNamePattern(std::string pattern);

  const std::string& text() const { return text_; }
  bool has_positions() const { return positions_; }
  bool has_index() const { return index_; }

  // The fields of a file name, or empty if it does not match. Throws lf::Error (naming the file)
  // for a match whose numbers are out of range.
  std::optional<FileNameFields> match(std::string_view file_name) const;

 private:
  // The pattern as a sequence of literal texts and placeholders.
  enum class Field { kLiteral, kRow, kCol, kX, kY, kIndex };
  struct Segment {
    Field field;
    std::string literal;
  };
  bool match_from(std::string_view name, std::size_t segment,
                  std::vector<std::string_view>& values) const;

  std::string text_;
  std::vector<Segment> segments_;
  bool positions_ = false;
  bool index_ = false;
};

}  // namespace lf
