#pragma once

#include <istream>
#include <ostream>
#include <string>

#include "common/samples.h"
#include "io/lines.h"

namespace ratem::io {

// Reads an events file: header `t,modality,event`, t in seconds, event a
// non-negative integer, rows in time order, any number of modalities (in
// order of first appearance); blank lines are ignored, fields may be padded
// with spaces. Throws LogError naming `file_name` and the line ("f.csv:12:
// ...") for a bad header, an invalid modality name, a non-numeric or negative
// event, a non-finite or decreasing time, a wrong number of columns or no
// events at all.
ratem::EventStream ReadEventsCsv(std::istream& in, const std::string& file_name);

// Reads the events file `path` (plain or gzip); a missing or unreadable file
// is a LogError as ReadLines throws.
ratem::EventStream ReadEventsCsvFile(const std::string& path);

// Writes a stream in the same format, times with 10 significant digits.
void WriteEventsCsv(const ratem::EventStream& stream, std::ostream& out);

}  // namespace ratem::io
