#include "codec/image_file.h"

#include <algorithm>
#include <string>

#include "codec/jpeg.h"
#include "codec/png.h"
#include "common/error.h"
#include "common/file_io.h"

namespace lf {
namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace

bool is_jpeg(std::span<const std::uint8_t> bytes) {
  return bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF;
}

bool is_png(std::span<const std::uint8_t> bytes) {
  return bytes.size() >= 8 && bytes[0] == 0x89 && bytes[1] == 'P' && bytes[2] == 'N' &&
         bytes[3] == 'G';
}

Image decode_image_file(std::span<const std::uint8_t> bytes, const std::filesystem::path& path) {
  try {
    if (is_png(bytes)) return decode_png(bytes);
    if (is_jpeg(bytes)) return decode_jpeg(bytes);
  } catch (const Error& e) {
    throw Error(path.string() + ": " + e.what());
  }
  throw Error(path.string() + ": not a PNG or JPEG file");
}

Image read_image_file(const std::filesystem::path& path) {
  return decode_image_file(read_file(path), path);
}

void write_image_file(const std::filesystem::path& path, const Image& image, int jpeg_quality) {
  const std::string ext = lower_extension(path);
  if (ext == ".png") {
    write_file_atomic(path, encode_png(image));
  } else if (ext == ".jpg" || ext == ".jpeg") {
    write_file_atomic(path, encode_jpeg(image, jpeg_quality, ChromaSubsampling::k444));
  } else {
    throw Error(path.string() + ": unknown image extension (use .png or .jpg)");
  }
}

}  // namespace lf
