#include "net/datagram_log.h"

#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/delimited_message_util.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ratem::net {
namespace {

std::string GzipError(gzFile file) {
  int code = Z_OK;
  const char* message = gzerror(file, &code);
  if (code == Z_ERRNO)
    return std::strerror(errno);
  return message != nullptr && *message != '\0' ? message : "zlib error " + std::to_string(code);
}

}  // namespace

LogWriter::LogWriter(const std::string& path, wire::LogHeader header) : path_(path) {
  // "x": O_EXCL, so that an existing log is never replaced.
  file_ = gzopen(path.c_str(), "wbx");
  if (file_ == nullptr) {
    throw std::runtime_error(
        "log " + path + ": cannot create: " +
        (errno == EEXIST ? "the file exists (a log is never overwritten)" : std::strerror(errno)));
  }
  header.set_magic(kLogMagic);
  header.set_format_version(kLogFormatVersion);
  try {
    Write(header);
  } catch (...) {
    gzclose(file_);  // a constructor that throws runs no destructor
    file_ = nullptr;
    throw;
  }
}

LogWriter::~LogWriter() {
  if (file_ != nullptr)
    gzclose(file_);
}

void LogWriter::Write(const google::protobuf::MessageLite& message) {
  if (file_ == nullptr)
    throw std::runtime_error("log " + path_ + ": written after Close");
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream out(&bytes);
    if (!google::protobuf::util::SerializeDelimitedToZeroCopyStream(message, &out))
      throw std::runtime_error("log " + path_ + ": cannot serialise a record");
  }
  if (bytes.size() > kMaxLogMessage + 8)
    throw std::runtime_error("log " + path_ + ": a record of " + std::to_string(bytes.size()) +
                             " bytes, more than a log holds");
  if (gzwrite(file_, bytes.data(), static_cast<unsigned>(bytes.size())) !=
      static_cast<int>(bytes.size()))
    throw std::runtime_error("log " + path_ + ": cannot write: " + GzipError(file_));
  bytes_ += bytes.size();
}

void LogWriter::Append(const wire::LogRecord& record) {
  Write(record);
  ++records_;
}

void LogWriter::Flush() {
  if (file_ != nullptr && gzflush(file_, Z_SYNC_FLUSH) != Z_OK)
    throw std::runtime_error("log " + path_ + ": cannot write: " + GzipError(file_));
}

void LogWriter::Close() {
  if (file_ == nullptr)
    return;
  const int rc = gzclose(file_);
  file_ = nullptr;
  if (rc != Z_OK)
    throw std::runtime_error("log " + path_ + ": cannot close: zlib error " + std::to_string(rc));
}

LogReader::LogReader(const std::string& path) : path_(path) {
  file_ = gzopen(path.c_str(), "rb");
  if (file_ == nullptr)
    throw std::runtime_error("log " + path + ": cannot open: " + std::strerror(errno));
  try {
    CheckHeader();
  } catch (...) {
    gzclose(file_);  // a constructor that throws runs no destructor
    file_ = nullptr;
    throw;
  }
}

void LogReader::CheckHeader() {
  const std::string& path = path_;
  const bool read = Read(&header_);
  // zlib reads a file that is not gzip as it is; a log is always gzip.
  if (gzdirect(file_) == 1)
    throw std::runtime_error("log " + path + ": not a gzip file, not a ratem log");
  if (!read) {
    throw std::runtime_error(problem_.empty() ? "log " + path + ": empty, not a ratem log"
                                              : problem_);
  }
  if (header_.magic() != kLogMagic)
    throw std::runtime_error("log " + path + ": not a ratem datagram log (wrong magic number)");
  if (header_.format_version() != kLogFormatVersion) {
    throw std::runtime_error("log " + path + ": format version " +
                             std::to_string(header_.format_version()) + "; this build reads " +
                             std::to_string(kLogFormatVersion));
  }
}

LogReader::~LogReader() {
  if (file_ != nullptr)
    gzclose(file_);
}

std::string LogReader::Fail(const std::string& why) const {
  return "log " + path_ + ": " + why + " after " + std::to_string(records_) + " records";
}

bool LogReader::Read(google::protobuf::MessageLite* message) {
  // The size: a varint of at most 5 bytes.
  std::uint32_t size = 0;
  for (int i = 0;; ++i) {
    const int c = gzgetc(file_);
    if (c < 0) {
      int code = Z_OK;
      gzerror(file_, &code);
      if (code != Z_OK)
        problem_ = Fail("ends early (" + GzipError(file_) + ")");
      else if (i > 0)
        problem_ = Fail("cut off inside a record's size");
      return false;
    }
    size |= static_cast<std::uint32_t>(c & 0x7F) << (7 * i);
    if ((c & 0x80) == 0)
      break;
    if (i == 4) {
      problem_ = Fail("a malformed record size");
      return false;
    }
  }
  if (size > kMaxLogMessage) {
    problem_ = Fail("a record of " + std::to_string(size) + " bytes, more than " +
                    std::to_string(kMaxLogMessage) + " (a corrupt file)");
    return false;
  }
  std::string bytes(size, '\0');
  const int n = size == 0 ? 0 : gzread(file_, bytes.data(), size);
  if (n != static_cast<int>(size)) {
    int code = Z_OK;
    gzerror(file_, &code);
    problem_ = Fail(code != Z_OK ? "ends early (" + GzipError(file_) + ")"
                                 : std::string("cut off inside a record"));
    return false;
  }
  if (!message->ParseFromString(bytes)) {
    problem_ = Fail("a record that is not a protobuf message");
    return false;
  }
  return true;
}

std::optional<wire::LogRecord> LogReader::Next() {
  if (!problem_.empty())
    return std::nullopt;
  wire::LogRecord record;
  if (!Read(&record))
    return std::nullopt;
  if (record.datagram().size() > kMaxLogMessage) {
    problem_ = Fail("a record with an oversized datagram");
    return std::nullopt;
  }
  ++records_;
  return record;
}

}  // namespace ratem::net
