#pragma once

// The datagram log (proto/datagram_log.proto): what ratem-record writes and
// `ratem-feed --replay` reads. A gzip file of length-delimited protobuf
// messages: one LogHeader, then LogRecords. Plain file I/O, no sockets.

#include <zlib.h>

#include <cstdint>
#include <optional>
#include <string>

#include "datagram_log.pb.h"

namespace ratem::net {

// LogHeader.magic: "RLOG".
inline constexpr std::uint32_t kLogMagic = 0x524C4F47;
inline constexpr std::uint32_t kLogFormatVersion = 1;
// The largest message in a log: a record holds one datagram (at most
// kMaxDatagram bytes) and a few fields; a header holds a few taps.
inline constexpr std::uint32_t kMaxLogMessage = 64 * 1024;

// Writes a log. Every error throws std::runtime_error naming the file.
class LogWriter {
 public:
  // Creates `path`, which must not exist yet (a log is never overwritten),
  // and writes `header` with magic and version set.
  LogWriter(const std::string& path, wire::LogHeader header);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  void Append(const wire::LogRecord& record);
  // Everything appended so far reaches the file as a complete gzip block: a
  // log cut off after a Flush keeps every record before it.
  void Flush();
  // Writes the gzip trailer. The destructor closes too, but cannot report.
  void Close();

  const std::string& path() const { return path_; }
  std::uint64_t records() const { return records_; }
  // Uncompressed bytes written, header included.
  std::uint64_t bytes() const { return bytes_; }

 private:
  void Write(const google::protobuf::MessageLite& message);

  std::string path_;
  gzFile file_ = nullptr;
  std::uint64_t records_ = 0;
  std::uint64_t bytes_ = 0;
};

// Reads a log record by record, so that a log of any length replays in
// constant memory.
class LogReader {
 public:
  // Opens `path` and reads the header. Throws std::runtime_error naming the
  // file if it cannot be opened, is not a ratem log (magic) or has another
  // format version.
  explicit LogReader(const std::string& path);
  ~LogReader();
  LogReader(const LogReader&) = delete;
  LogReader& operator=(const LogReader&) = delete;

  const wire::LogHeader& header() const { return header_; }
  // The next record, or nullopt at the end. After nullopt, problem() is empty
  // when the log ended cleanly, and otherwise says why it ended early (cut
  // off, a bad gzip check, a malformed record), naming the file and the
  // number of records read before.
  std::optional<wire::LogRecord> Next();
  const std::string& problem() const { return problem_; }
  std::uint64_t records() const { return records_; }

 private:
  // Reads one delimited message; false at a clean end of file or on a
  // problem (then problem_ is set).
  bool Read(google::protobuf::MessageLite* message);
  std::string Fail(const std::string& why) const;
  // Reads and checks the header; throws as the constructor does.
  void CheckHeader();

  std::string path_;
  gzFile file_ = nullptr;
  wire::LogHeader header_;
  std::uint64_t records_ = 0;
  std::string problem_;
};

}  // namespace ratem::net
