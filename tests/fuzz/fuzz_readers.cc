// libFuzzer target: any file given to the CARMEN reader, the samples CSV
// reader or the UCI sonar reader is read or refused with a LogError naming
// file and line. The first byte picks the reader.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "io/carmen.h"
#include "io/samples_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0)
    return 0;
  static const std::string path = "/tmp/ratem-fuzz-reader-" + std::to_string(::getpid());
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    switch (data[0] % 3) {
      case 0:
        ratem::io::ReadCarmen(path);
        break;
      case 1:
        ratem::io::ReadSamplesCsv(path);
        break;
      default:
        ratem::io::ReadUciSonar(path, "sonar", 9.0);
        break;
    }
  } catch (const ratem::io::LogError&) {
  }
  return 0;
}
