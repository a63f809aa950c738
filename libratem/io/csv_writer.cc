#include "io/csv_writer.h"

#include <charconv>
#include <stdexcept>
#include <system_error>

namespace ratem::io {
namespace {

template <typename... Format>
void AppendChars(std::string& out, Format... format) {
  char buffer[400];  // %.*f of the largest double with a few decimals
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, format...);
  if (error != std::errc())
    throw std::invalid_argument("CsvWriter: a number does not fit its buffer");
  out.append(buffer, end);
}

}  // namespace

CsvWriter::CsvWriter(const std::string& path) : path_(path), file_(path), out_(&file_) {
  if (!file_)
    throw std::runtime_error("cannot write '" + path + "'");
}

CsvWriter::CsvWriter(std::ostream& out) : out_(&out) {}

void CsvWriter::Header(const std::vector<std::string>& names) {
  for (const std::string& name : names)
    Text(name);
  EndRow();
}

void CsvWriter::Separate() {
  if (!first_field_)
    row_.push_back(',');
  first_field_ = false;
}

CsvWriter& CsvWriter::Text(std::string_view text) {
  Separate();
  row_ += text;
  return *this;
}

CsvWriter& CsvWriter::Number(double value) {
  Separate();
  AppendChars(row_, value);
  return *this;
}

CsvWriter& CsvWriter::Fixed(double value, int decimals) {
  Separate();
  AppendChars(row_, value, std::chars_format::fixed, decimals);
  return *this;
}

CsvWriter& CsvWriter::Significant(double value, int digits) {
  Separate();
  AppendChars(row_, value, std::chars_format::general, digits);
  return *this;
}

CsvWriter& CsvWriter::Integer(std::int64_t value) {
  Separate();
  AppendChars(row_, value);
  return *this;
}

void CsvWriter::EndRow() {
  row_.push_back('\n');
  out_->write(row_.data(), static_cast<std::streamsize>(row_.size()));
  row_.clear();
  first_field_ = true;
  if (!path_.empty() && !*out_)
    throw std::runtime_error("writing '" + path_ + "' failed");
}

void CsvWriter::Close() {
  out_->flush();
  if (path_.empty())
    return;
  file_.close();
  if (!file_)
    throw std::runtime_error("writing '" + path_ + "' failed");
}

}  // namespace ratem::io
