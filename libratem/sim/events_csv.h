#pragma once

#include <istream>
#include <stdexcept>
#include <string>

#include "sim/scenario.h"

namespace ratem::sim {

// A bad input file; the message names the file and line ("f.csv:12: ...").
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads an events file: header `t,modality,event`, t in seconds, event a
// non-negative integer, rows in time order, any number of modalities (in
// order of first appearance). Throws InputError naming `file_name` and the
// line for a bad header, an invalid modality name, a non-numeric or negative
// event, a non-finite or decreasing time, or a wrong number of columns.
EventStream ReadEventsCsv(std::istream& in, const std::string& file_name);

// Opens and reads `path`; a missing or unreadable file is an InputError.
EventStream ReadEventsCsvFile(const std::string& path);

// Writes a stream in the same format.
void WriteEventsCsv(const EventStream& stream, std::ostream& out);

}  // namespace ratem::sim
