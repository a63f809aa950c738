#include "io/lines.h"

#include <zlib.h>

#include <cerrno>
#include <cstring>
#include <memory>

namespace ratem::io {

std::vector<std::string> ReadLines(const std::string& path) {
  errno = 0;
  const std::unique_ptr<gzFile_s, int (*)(gzFile)> file(gzopen(path.c_str(), "rb"), gzclose);
  if (file == nullptr) {
    throw LogError(path +
                   ": cannot open: " + (errno != 0 ? std::strerror(errno) : "out of memory"));
  }
  const auto fail = [&]() {
    int code = Z_OK;
    std::string message = gzerror(file.get(), &code);
    if (code == Z_ERRNO)
      throw LogError(path + ": cannot read: " + std::strerror(errno));
    if (message.starts_with(path + ": "))  // zlib prefixes the path
      message.erase(0, path.size() + 2);
    throw LogError(path + ": corrupt or truncated gzip data: " + message);
  };
  std::string text;
  std::vector<char> buffer(1 << 16);
  while (true) {
    const int n = gzread(file.get(), buffer.data(), static_cast<unsigned>(buffer.size()));
    if (n < 0)
      fail();
    if (n == 0)
      break;
    text.append(buffer.data(), static_cast<std::size_t>(n));
  }
  int code = Z_OK;
  gzerror(file.get(), &code);
  if (code != Z_OK)
    fail();

  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    const std::size_t next = end == std::string::npos ? text.size() : end + 1;
    if (end == std::string::npos)
      end = text.size();
    if (end > start && text[end - 1] == '\r')
      --end;
    lines.emplace_back(text, start, end - start);
    start = next;
  }
  return lines;
}

}  // namespace ratem::io
