#include "config/toml.h"

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <system_error>

namespace ratem::config {
namespace {

constexpr int kMaxArrayDepth = 32;
constexpr std::size_t kMaxDescribedLength = 60;

std::string Locate(const std::string& file, int line, const std::string& problem) {
  if (line > 0) {
    return file + ":" + std::to_string(line) + ": " + problem;
  }
  return file + ": " + problem;
}

bool IsDigit(char c) {
  return c >= '0' && c <= '9';
}

bool IsAlpha(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

bool IsBareKeyChar(char c) {
  return IsAlpha(c) || IsDigit(c) || c == '_' || c == '-';
}

bool IsTokenChar(char c) {
  return IsBareKeyChar(c) || c == '+' || c == '.' || c == ':';
}

bool IsHexDigit(char c) {
  return IsDigit(c) || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

int HexValue(char c) {
  if (IsDigit(c)) {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  return c - 'A' + 10;
}

std::string HexByte(unsigned char c) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  return std::string{kHex[c >> 4], kHex[c & 0xF]};
}

// The first `max_length` bytes of `s`, or fewer so as not to split a UTF-8
// sequence.
std::string_view Cut(std::string_view s, std::size_t max_length) {
  if (s.size() <= max_length) {
    return s;
  }
  while (max_length > 0 && (static_cast<unsigned char>(s[max_length]) & 0xC0) == 0x80) {
    --max_length;
  }
  return s.substr(0, max_length);
}

// `s` with control bytes shown as \xNN, cut to about `max_length` bytes plus
// "...".
std::string Printable(std::string_view s, std::size_t max_length = 40) {
  std::string out;
  bool cut = s.size() > max_length;
  s = Cut(s, max_length);
  for (char c : s) {
    auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7F) {
      out += "\\x" + HexByte(u);
    } else {
      out += c;
    }
  }
  return cut ? out + "..." : out;
}

void AppendUtf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

// Rejects invalid UTF-8, control characters other than tab and newline, and
// carriage returns that do not start a CRLF line ending.
void CheckEncoding(std::string_view text, const std::string& file) {
  int line = 1;
  std::size_t i = 0;
  while (i < text.size()) {
    auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      ++line;
      ++i;
      continue;
    }
    if (c == '\r') {
      if (i + 1 < text.size() && text[i + 1] == '\n') {
        ++i;
        continue;
      }
      throw ConfigError(file, line, "carriage return not followed by a line feed");
    }
    if ((c < 0x20 && c != '\t') || c == 0x7F) {
      throw ConfigError(file, line, "control character U+00" + HexByte(c) + " not allowed");
    }
    if (c < 0x80) {
      ++i;
      continue;
    }
    std::size_t length = 0;
    std::uint32_t cp = 0;
    std::uint32_t min = 0;
    if ((c & 0xE0) == 0xC0) {
      length = 2;
      cp = c & 0x1F;
      min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      length = 3;
      cp = c & 0x0F;
      min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      length = 4;
      cp = c & 0x07;
      min = 0x10000;
    } else {
      throw ConfigError(file, line, "invalid UTF-8 byte 0x" + HexByte(c));
    }
    if (i + length > text.size()) {
      throw ConfigError(file, line, "truncated UTF-8 sequence");
    }
    for (std::size_t k = 1; k < length; ++k) {
      auto cont = static_cast<unsigned char>(text[i + k]);
      if ((cont & 0xC0) != 0x80) {
        throw ConfigError(file, line, "invalid UTF-8 sequence");
      }
      cp = (cp << 6) | (cont & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      throw ConfigError(file, line, "invalid UTF-8 sequence");
    }
    i += length;
  }
}

// Recursive-descent parser over a whole text; throws ConfigError on the
// first problem.
class Parser {
 public:
  Parser(std::string_view text, const std::string& file) : text_(text), file_(file) {}

  Document ParseDocument() {
    CheckEncoding(text_, file_);
    Document doc;
    doc.file = file_;
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") {
      pos_ = 3;
    }
    std::string section;
    while (!AtEnd()) {
      SkipSpaces();
      SkipComment();
      if (AtLineEnd()) {
        ConsumeNewline();
      } else if (Peek() == '[') {
        section = ParseHeader();
      } else {
        ParseKeyValue(section, doc);
      }
    }
    return doc;
  }

  Value ParseSingleValue() {
    CheckEncoding(text_, file_);
    SkipFiller();
    if (AtEnd()) {
      Fail(line_, "missing value");
    }
    Value value = ParseValue(0);
    SkipFiller();
    if (!AtEnd()) {
      Fail(line_, "unexpected text after the value: '" + Printable(text_.substr(pos_)) + "'");
    }
    return value;
  }

 private:
  [[noreturn]] void Fail(int line, const std::string& problem) const {
    throw ConfigError(file_, line, problem);
  }

  [[noreturn]] void Unsupported(int line, const std::string& what) const {
    Fail(line, "unsupported TOML: " + what);
  }

  bool AtEnd() const { return pos_ >= text_.size(); }

  char Peek(std::size_t ahead = 0) const {
    return pos_ + ahead < text_.size() ? text_[pos_ + ahead] : '\0';
  }

  bool AtLineEnd() const { return AtEnd() || Peek() == '\n' || Peek() == '\r'; }

  std::string Found() const {
    if (AtEnd()) {
      return "end of file";
    }
    if (AtLineEnd()) {
      return "end of line";
    }
    std::size_t end = text_.find_first_of("\r\n", pos_);
    return "'" + Printable(text_.substr(pos_, end == std::string_view::npos ? end : end - pos_)) +
           "'";
  }

  void SkipSpaces() {
    while (Peek() == ' ' || Peek() == '\t') {
      ++pos_;
    }
  }

  void SkipComment() {
    if (Peek() == '#') {
      while (!AtLineEnd()) {
        ++pos_;
      }
    }
  }

  void ConsumeNewline() {
    if (Peek() == '\r') {
      ++pos_;
    }
    if (Peek() == '\n') {
      ++pos_;
      ++line_;
    }
  }

  // Skips whitespace, comments and newlines, as allowed inside arrays.
  void SkipFiller() {
    while (true) {
      SkipSpaces();
      SkipComment();
      if (AtEnd() || !AtLineEnd()) {
        return;
      }
      ConsumeNewline();
    }
  }

  void ExpectLineEnd(const std::string& after) {
    SkipSpaces();
    SkipComment();
    if (!AtLineEnd()) {
      Fail(line_, "unexpected text after " + after + ": " + Found());
    }
    ConsumeNewline();
  }

  std::string ParseBareKey(const std::string& what) {
    if (Peek() == '"' || Peek() == '\'') {
      Unsupported(line_, "quoted keys");
    }
    std::size_t start = pos_;
    while (IsBareKeyChar(Peek())) {
      ++pos_;
    }
    if (pos_ == start) {
      Fail(line_, "expected " + what + ", found " + Found());
    }
    return std::string(text_.substr(start, pos_ - start));
  }

  std::string ParseHeader() {
    int header_line = line_;
    ++pos_;
    if (Peek() == '[') {
      Unsupported(line_, "arrays of tables ([[...]])");
    }
    SkipSpaces();
    std::string name = ParseBareKey("a table name");
    SkipSpaces();
    while (Peek() == '.') {
      ++pos_;
      SkipSpaces();
      name += "." + ParseBareKey("a table name after '.'");
      SkipSpaces();
    }
    if (Peek() != ']') {
      Fail(line_, "expected ']' to close table header [" + name + ", found " + Found());
    }
    ++pos_;
    ExpectLineEnd("table header [" + name + "]");
    DefineTable(name, header_line);
    return name;
  }

  void DefineTable(const std::string& name, int line) {
    if (auto it = tables_.find(name); it != tables_.end()) {
      Fail(line, "duplicate table [" + name + "] (first defined at line " +
                     std::to_string(it->second) + ")");
    }
    for (std::size_t dot = 0; dot != std::string::npos;) {
      dot = name.find('.', dot + 1);
      std::string prefix = name.substr(0, dot);
      if (auto it = keys_.find(prefix); it != keys_.end()) {
        Fail(line, "table [" + name + "] conflicts with key '" + prefix + "' defined at line " +
                       std::to_string(it->second));
      }
      if (dot != std::string::npos) {
        implicit_tables_.emplace(prefix, line);
      }
    }
    tables_.emplace(name, line);
  }

  void DefineKey(const std::string& key, int line) {
    if (auto it = keys_.find(key); it != keys_.end()) {
      Fail(line, "duplicate key '" + key + "' (first defined at line " +
                     std::to_string(it->second) + ")");
    }
    for (const auto* tables : {&tables_, &implicit_tables_}) {
      if (auto it = tables->find(key); it != tables->end()) {
        Fail(line, "key '" + key + "' conflicts with table [" + key + "] defined at line " +
                       std::to_string(it->second));
      }
    }
    keys_.emplace(key, line);
  }

  void ParseKeyValue(const std::string& section, Document& doc) {
    int key_line = line_;
    std::string key = ParseBareKey("a key or a [table] header");
    std::string full = section.empty() ? key : section + "." + key;
    SkipSpaces();
    if (Peek() == '.') {
      Unsupported(line_, "dotted keys ('" + key + ".'); use a [table] header instead");
    }
    if (Peek() != '=') {
      Fail(line_, "expected '=' after key '" + key + "', found " + Found());
    }
    ++pos_;
    SkipSpaces();
    if (AtLineEnd() || Peek() == '#') {
      Fail(line_, "missing value for key '" + full + "'");
    }
    Value value = ParseValue(0);
    ExpectLineEnd("the value of key '" + full + "'");
    DefineKey(full, key_line);
    doc.entries.emplace_back(std::move(full), std::move(value));
  }

  Value ParseValue(int depth) {
    std::size_t start = pos_;
    Value value;
    value.line = line_;
    char c = Peek();
    if (c == '"') {
      value.kind = Value::Kind::kString;
      value.string = ParseBasicString();
    } else if (c == '\'') {
      value.kind = Value::Kind::kString;
      value.string = ParseLiteralString();
    } else if (c == '[') {
      value.kind = Value::Kind::kArray;
      value.array = ParseArray(depth);
    } else if (c == '{') {
      Unsupported(line_, "inline tables ({...})");
    } else {
      ParseScalar(value);
    }
    value.text = std::string(text_.substr(start, pos_ - start));
    return value;
  }

  std::string ParseBasicString() {
    int start_line = line_;
    if (text_.substr(pos_, 3) == "\"\"\"") {
      Unsupported(line_, "multi-line strings (\"\"\")");
    }
    ++pos_;
    std::string out;
    while (true) {
      if (AtLineEnd()) {
        Fail(start_line, "unterminated string (missing closing '\"')");
      }
      char c = text_[pos_++];
      if (c == '"') {
        return out;
      }
      if (c != '\\') {
        out += c;
        continue;
      }
      if (AtLineEnd()) {
        Fail(start_line, "unterminated string (a backslash at the end of a line is unsupported)");
      }
      char e = text_[pos_++];
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case 'n':
          out += '\n';
          break;
        case 't':
          out += '\t';
          break;
        case 'r':
          out += '\r';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'u':
          AppendUtf8(out, ParseCodePoint(4));
          break;
        case 'U':
          AppendUtf8(out, ParseCodePoint(8));
          break;
        default:
          Fail(line_, "invalid escape '\\" + Printable(std::string(1, e)) + "' in string");
      }
    }
  }

  std::uint32_t ParseCodePoint(int digits) {
    std::uint32_t cp = 0;
    for (int k = 0; k < digits; ++k) {
      if (!IsHexDigit(Peek())) {
        Fail(line_, "invalid \\" + std::string(digits == 4 ? "u" : "U") + " escape: expected " +
                        std::to_string(digits) + " hexadecimal digits");
      }
      cp = (cp << 4) | static_cast<std::uint32_t>(HexValue(text_[pos_++]));
    }
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      Fail(line_, "escape names an invalid Unicode code point");
    }
    return cp;
  }

  std::string ParseLiteralString() {
    int start_line = line_;
    if (text_.substr(pos_, 3) == "'''") {
      Unsupported(line_, "multi-line literal strings (''')");
    }
    ++pos_;
    std::size_t start = pos_;
    while (!AtLineEnd() && Peek() != '\'') {
      ++pos_;
    }
    if (AtLineEnd()) {
      Fail(start_line, "unterminated string (missing closing \"'\")");
    }
    std::string out(text_.substr(start, pos_ - start));
    ++pos_;
    return out;
  }

  std::vector<Value> ParseArray(int depth) {
    int open_line = line_;
    if (depth >= kMaxArrayDepth) {
      Fail(line_, "arrays nested more than " + std::to_string(kMaxArrayDepth) + " deep");
    }
    if (depth == 0) {
      outer_array_line_ = open_line;
    }
    ++pos_;
    std::vector<Value> elements;
    while (true) {
      SkipFiller();
      if (AtEnd()) {
        Fail(open_line, "unterminated array (missing ']')");
      }
      if (Peek() == ']') {
        break;
      }
      elements.push_back(ParseValue(depth + 1));
      SkipFiller();
      if (AtEnd()) {
        Fail(open_line, "unterminated array (missing ']')");
      }
      if (Peek() == ']') {
        break;
      }
      if (Peek() != ',') {
        Fail(line_, "expected ',' or ']' in the array opened at line " + std::to_string(open_line) +
                        ", found " + Found());
      }
      ++pos_;
    }
    ++pos_;
    if (depth == 0) {
      outer_array_line_ = 0;
    }
    return elements;
  }

  void ParseScalar(Value& value) {
    std::size_t start = pos_;
    while (IsTokenChar(Peek())) {
      ++pos_;
    }
    std::string_view token = text_.substr(start, pos_ - start);
    if (token.empty()) {
      Fail(line_, "expected a value, found " + Found());
    }
    if (token == "true" || token == "false") {
      value.kind = Value::Kind::kBool;
      value.boolean = token == "true";
      return;
    }
    std::string_view body = token;
    if (body[0] == '+' || body[0] == '-') {
      body.remove_prefix(1);
    }
    if (body == "inf" || body == "nan") {
      Unsupported(line_, "inf and nan floats");
    }
    auto digits_at = [&](std::size_t from, std::size_t count) {
      if (token.size() < from + count) {
        return false;
      }
      for (std::size_t k = from; k < from + count; ++k) {
        if (!IsDigit(token[k])) {
          return false;
        }
      }
      return true;
    };
    if ((digits_at(0, 4) && token.size() > 4 && token[4] == '-') ||
        (digits_at(0, 2) && token.size() > 2 && token[2] == ':')) {
      Unsupported(line_, "dates and times ('" + Printable(token) + "')");
    }
    if (body.size() > 1 && body[0] == '0' && (body[1] == 'x' || body[1] == 'o' || body[1] == 'b')) {
      Unsupported(line_, "hexadecimal, octal and binary integers ('" + Printable(token) + "')");
    }
    if (body.empty() || !IsDigit(body[0])) {
      if (body.size() != token.size() || body[0] == '.') {
        Fail(line_, "invalid number '" + Printable(token) + "'");
      }
      std::string problem = "invalid value '" + Printable(token) + "' (strings must be quoted)";
      if (outer_array_line_ > 0 && outer_array_line_ != line_) {
        problem +=
            " in the array opened at line " + std::to_string(outer_array_line_) + " (missing ']'?)";
      }
      Fail(line_, problem);
    }
    ParseNumber(token, value);
  }

  void ParseNumber(std::string_view token, Value& value) {
    auto invalid = [&]() { Fail(line_, "invalid number '" + Printable(token) + "'"); };
    std::size_t i = 0;
    bool negative = false;
    if (token[0] == '+' || token[0] == '-') {
      negative = token[0] == '-';
      ++i;
    }
    auto read_digits = [&](std::string& out) {
      bool last_underscore = false;
      while (i < token.size() && (IsDigit(token[i]) || token[i] == '_')) {
        if (token[i] == '_') {
          if (out.empty() || last_underscore) {
            invalid();
          }
          last_underscore = true;
        } else {
          out += token[i];
          last_underscore = false;
        }
        ++i;
      }
      if (out.empty() || last_underscore) {
        invalid();
      }
    };
    std::string integer_part;
    std::string fraction;
    std::string exponent;
    read_digits(integer_part);
    if (integer_part.size() > 1 && integer_part[0] == '0') {
      Fail(line_, "leading zeros are not allowed ('" + Printable(token) + "')");
    }
    bool is_float = false;
    if (i < token.size() && token[i] == '.') {
      ++i;
      read_digits(fraction);
      is_float = true;
    }
    if (i < token.size() && (token[i] == 'e' || token[i] == 'E')) {
      ++i;
      if (i < token.size() && (token[i] == '+' || token[i] == '-')) {
        exponent += token[i++];
      }
      std::string exponent_digits;
      read_digits(exponent_digits);
      exponent += exponent_digits;
      is_float = true;
    }
    if (i != token.size()) {
      invalid();
    }
    if (!is_float) {
      std::uint64_t limit = negative ? std::uint64_t{1} << 63 : (std::uint64_t{1} << 63) - 1;
      std::uint64_t magnitude = 0;
      for (char d : integer_part) {
        auto digit = static_cast<std::uint64_t>(d - '0');
        if (magnitude > (limit - digit) / 10) {
          Fail(line_, "integer '" + Printable(token) + "' out of range");
        }
        magnitude = magnitude * 10 + digit;
      }
      value.kind = Value::Kind::kInteger;
      value.integer = negative ? static_cast<std::int64_t>(0 - magnitude)
                               : static_cast<std::int64_t>(magnitude);
      return;
    }
    std::string clean = (negative ? "-" : "") + integer_part;
    if (!fraction.empty()) {
      clean += "." + fraction;
    }
    if (!exponent.empty()) {
      clean += "e" + exponent;
    }
    double number = 0.0;
    auto [end, ec] = std::from_chars(clean.data(), clean.data() + clean.size(), number);
    if (ec == std::errc::result_out_of_range) {
      Fail(line_, "float '" + Printable(token) + "' out of range");
    }
    if (ec != std::errc() || end != clean.data() + clean.size()) {
      invalid();
    }
    value.kind = Value::Kind::kFloat;
    value.number = number;
  }

  std::string_view text_;
  const std::string& file_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int outer_array_line_ = 0;
  std::map<std::string, int> keys_;
  std::map<std::string, int> tables_;
  std::map<std::string, int> implicit_tables_;
};

std::string Render(const Value& value) {
  switch (value.kind) {
    case Value::Kind::kString:
      return QuoteString(value.string);
    case Value::Kind::kArray: {
      std::string out = "[";
      for (std::size_t k = 0; k < value.array.size(); ++k) {
        out += (k == 0 ? "" : ", ") + Render(value.array[k]);
        if (out.size() > kMaxDescribedLength) {
          break;
        }
      }
      return out + "]";
    }
    case Value::Kind::kInteger:
      if (value.text.empty()) {
        return std::to_string(value.integer);
      }
      break;
    case Value::Kind::kFloat:
      if (value.text.empty()) {
        char buffer[64];
        auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value.number);
        return ec == std::errc() ? std::string(buffer, end) : std::string("?");
      }
      break;
    case Value::Kind::kBool:
      return value.boolean ? "true" : "false";
  }
  return Printable(value.text, kMaxDescribedLength);
}

}  // namespace

ConfigError::ConfigError(std::string file, int line, std::string problem)
    : std::runtime_error(Locate(file, line, problem)),
      file_(std::move(file)),
      line_(line > 0 ? line : 0),
      problem_(std::move(problem)) {}

Document ParseToml(std::string_view text, const std::string& file_name) {
  return Parser(text, file_name).ParseDocument();
}

Value ParseTomlValue(std::string_view text, const std::string& file_name) {
  return Parser(text, file_name).ParseSingleValue();
}

Document LoadTomlFile(const std::string& path) {
  errno = 0;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) {
    throw ConfigError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  }
  std::string text;
  char buffer[8192];
  while (true) {
    errno = 0;
    std::size_t n = std::fread(buffer, 1, sizeof buffer, file.get());
    text.append(buffer, n);
    if (n < sizeof buffer) {
      break;
    }
  }
  if (std::ferror(file.get())) {
    int error = errno;
    throw ConfigError(path, 0, std::string("cannot read: ") + std::strerror(error));
  }
  return ParseToml(text, path);
}

const Value* Find(const Document& doc, std::string_view key) {
  for (const auto& [name, value] : doc.entries) {
    if (name == key) {
      return &value;
    }
  }
  return nullptr;
}

std::string KindName(Value::Kind kind) {
  switch (kind) {
    case Value::Kind::kString:
      return "string";
    case Value::Kind::kInteger:
      return "integer";
    case Value::Kind::kFloat:
      return "float";
    case Value::Kind::kBool:
      return "bool";
    case Value::Kind::kArray:
      return "array";
  }
  return "value";
}

std::string Describe(const Value& value) {
  std::string rendered = Render(value);
  if (rendered.size() > kMaxDescribedLength) {
    rendered = std::string(Cut(rendered, kMaxDescribedLength)) + "...";
  }
  return KindName(value.kind) + " " + rendered;
}

std::string QuoteString(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    auto u = static_cast<unsigned char>(c);
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (u < 0x20 || u == 0x7F) {
          out += "\\u00" + HexByte(u);
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

}  // namespace ratem::config
