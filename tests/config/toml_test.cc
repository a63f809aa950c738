#include "config/toml.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace ratem::config {
namespace {

using Kind = Value::Kind;

// The message of the ConfigError that parsing `text` throws, or "" if none.
std::string ParseError(const std::string& text) {
  try {
    ParseToml(text, "t.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

const Value& Get(const Document& doc, const std::string& key) {
  const Value* value = Find(doc, key);
  if (value == nullptr) {
    throw std::runtime_error("missing key " + key);
  }
  return *value;
}

TEST(TomlTest, ParsesScalars) {
  Document doc = ParseToml(
      "s = \"laser \\\"one\\\" \\\\ \\n\\t end\"\n"
      "lit = 'C:\\path\\\"x\"'\n"
      "empty = \"\"\n"
      "i = 42\n"
      "neg = -17\n"
      "pos = +3\n"
      "big = 1_000_000\n"
      "zero = 0\n"
      "f = 1.5\n"
      "e = -2e-3\n"
      "E = 6.25E+2\n"
      "fu = 1_0.2_5\n"
      "t = true\n"
      "no = false\n",
      "t.toml");
  ASSERT_EQ(doc.entries.size(), 14u);
  EXPECT_EQ(doc.file, "t.toml");
  EXPECT_EQ(Get(doc, "s").kind, Kind::kString);
  EXPECT_EQ(Get(doc, "s").string, "laser \"one\" \\ \n\t end");
  EXPECT_EQ(Get(doc, "lit").string, "C:\\path\\\"x\"");
  EXPECT_EQ(Get(doc, "empty").string, "");
  EXPECT_EQ(Get(doc, "i").kind, Kind::kInteger);
  EXPECT_EQ(Get(doc, "i").integer, 42);
  EXPECT_EQ(Get(doc, "neg").integer, -17);
  EXPECT_EQ(Get(doc, "pos").integer, 3);
  EXPECT_EQ(Get(doc, "big").integer, 1000000);
  EXPECT_EQ(Get(doc, "zero").integer, 0);
  EXPECT_EQ(Get(doc, "f").kind, Kind::kFloat);
  EXPECT_DOUBLE_EQ(Get(doc, "f").number, 1.5);
  EXPECT_DOUBLE_EQ(Get(doc, "e").number, -2e-3);
  EXPECT_DOUBLE_EQ(Get(doc, "E").number, 625.0);
  EXPECT_DOUBLE_EQ(Get(doc, "fu").number, 10.25);
  EXPECT_EQ(Get(doc, "t").kind, Kind::kBool);
  EXPECT_TRUE(Get(doc, "t").boolean);
  EXPECT_FALSE(Get(doc, "no").boolean);
  EXPECT_EQ(Get(doc, "e").text, "-2e-3");
  EXPECT_EQ(Get(doc, "s").line, 1);
  EXPECT_EQ(Get(doc, "no").line, 14);
}

TEST(TomlTest, UnicodeEscapesBecomeUtf8) {
  Document doc = ParseToml("a = \"\\u00e9\\U0001F600\"\nb = \"d\\u00E9j\\u00e0 vu\"\n", "t.toml");
  EXPECT_EQ(Get(doc, "a").string, "\xC3\xA9\xF0\x9F\x98\x80");
  EXPECT_EQ(Get(doc, "b").string, "d\xC3\xA9j\xC3\xA0 vu");
}

TEST(TomlTest, RawUtf8IsKept) {
  Document doc = ParseToml("name = \"caf\xC3\xA9\" # comment \xE2\x9C\x93\n", "t.toml");
  EXPECT_EQ(Get(doc, "name").string, "caf\xC3\xA9");
}

TEST(TomlTest, IntegerLimits) {
  Document doc = ParseToml("max = 9223372036854775807\nmin = -9223372036854775808\n", "t.toml");
  EXPECT_EQ(Get(doc, "max").integer, std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(Get(doc, "min").integer, std::numeric_limits<std::int64_t>::min());
  EXPECT_NE(ParseError("a = 1\nmax = 9223372036854775808\n").find("t.toml:2: integer"),
            std::string::npos);
  EXPECT_NE(ParseError("min = -9223372036854775809\n").find("out of range"), std::string::npos);
  EXPECT_NE(ParseError("f = 1e999\n").find("t.toml:1: float '1e999' out of range"),
            std::string::npos);
}

TEST(TomlTest, TablesGiveDottedNamesInFileOrder) {
  Document doc = ParseToml(
      "top = 1\n"
      "[net]\n"
      "listen = \"0.0.0.0:7000\"\n"
      "  [ mapping.fusion ]  # comment\n"
      "c_l = 0.3\n"
      "[net2]\n"
      "listen = 2\n",
      "t.toml");
  ASSERT_EQ(doc.entries.size(), 4u);
  EXPECT_EQ(doc.entries[0].first, "top");
  EXPECT_EQ(doc.entries[1].first, "net.listen");
  EXPECT_EQ(doc.entries[2].first, "mapping.fusion.c_l");
  EXPECT_EQ(doc.entries[3].first, "net2.listen");
  EXPECT_EQ(doc.entries[2].second.line, 5);
}

TEST(TomlTest, CommentsBlankLinesAndCrlf) {
  Document doc = ParseToml(
      "# header comment\r\n"
      "\r\n"
      "   \t\r\n"
      "[a]   # a table\r\n"
      "x = 1 # trailing\r\n"
      "y = \"# not a comment\"\r\n"
      "\tz=2",
      "t.toml");
  ASSERT_EQ(doc.entries.size(), 3u);
  EXPECT_EQ(Get(doc, "a.x").line, 5);
  EXPECT_EQ(Get(doc, "a.y").string, "# not a comment");
  EXPECT_EQ(Get(doc, "a.z").integer, 2);
  EXPECT_EQ(Get(doc, "a.z").line, 7);
  EXPECT_TRUE(ParseToml("", "t.toml").entries.empty());
  EXPECT_TRUE(ParseToml("\xEF\xBB\xBF# bom\n", "t.toml").entries.empty());
}

TEST(TomlTest, Arrays) {
  Document doc = ParseToml(
      "empty = []\n"
      "one = [1]\n"
      "peers = [\n"
      "  \"127.0.0.1:7000\",  # first\n"
      "\n"
      "  '127.0.0.1:7001',\n"
      "]\n"
      "nested = [[1, 2], [], [\"a\", [true]]]\n"
      "mixed = [1, 2.5, \"x\", false]\n"
      "after = 3\n",
      "t.toml");
  EXPECT_EQ(Get(doc, "empty").kind, Kind::kArray);
  EXPECT_TRUE(Get(doc, "empty").array.empty());
  ASSERT_EQ(Get(doc, "one").array.size(), 1u);
  EXPECT_EQ(Get(doc, "one").array[0].integer, 1);
  const Value& peers = Get(doc, "peers");
  ASSERT_EQ(peers.array.size(), 2u);
  EXPECT_EQ(peers.array[0].string, "127.0.0.1:7000");
  EXPECT_EQ(peers.array[1].string, "127.0.0.1:7001");
  EXPECT_EQ(peers.line, 3);
  EXPECT_EQ(peers.array[1].line, 6);
  const Value& nested = Get(doc, "nested");
  ASSERT_EQ(nested.array.size(), 3u);
  EXPECT_EQ(nested.array[0].array[1].integer, 2);
  EXPECT_TRUE(nested.array[1].array.empty());
  EXPECT_TRUE(nested.array[2].array[1].array[0].boolean);
  const Value& mixed = Get(doc, "mixed");
  ASSERT_EQ(mixed.array.size(), 4u);
  EXPECT_EQ(mixed.array[1].kind, Kind::kFloat);
  EXPECT_EQ(Get(doc, "after").line, 10);
}

TEST(TomlTest, UnsupportedConstructsSayUnsupportedWithLine) {
  const std::vector<std::string> values = {
      "x = { a = 1 }",
      "x = 1979-05-27",
      "x = 1979-05-27T07:32:00Z",
      "x = 1979-05-27 07:32:00",
      "x = 07:32:00",
      "x = \"\"\"multi\"\"\"",
      "x = '''multi'''",
      "a.b = 1",
      "\"quoted\" = 1",
      "'quoted' = 1",
      "[[points]]",
      "[\"quoted table\"]",
      "x = 0x1F",
      "x = 0o17",
      "x = 0b101",
      "x = inf",
      "x = -inf",
      "x = nan",
      "x = +nan",
      "x = [1, {a = 1}]",
  };
  for (const std::string& line : values) {
    std::string error = ParseError("# first\n[s]\n" + line + "\n");
    EXPECT_NE(error.find("t.toml:3: unsupported TOML: "), std::string::npos)
        << line << " -> " << error;
  }
}

TEST(TomlTest, InvalidInputIsRejectedWithLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"x = laser", "invalid value 'laser' (strings must be quoted)"},
      {"x = True", "invalid value 'True'"},
      {"x =", "missing value for key 's.x'"},
      {"x = # comment", "missing value"},
      {"x 1", "expected '=' after key 'x'"},
      {"x = 1 2", "unexpected text after the value of key 's.x'"},
      {"x = \"a\" \"b\"", "unexpected text after"},
      {"x = 007", "leading zeros"},
      {"x = 01.5", "leading zeros"},
      {"x = 1__0", "invalid number '1__0'"},
      {"x = 1_", "invalid number"},
      {"x = 1.", "invalid number"},
      {"x = .5", "invalid number"},
      {"x = 1e", "invalid number"},
      {"x = 1.5.2", "invalid number"},
      {"x = -", "invalid number"},
      {"x = \"\\q\"", "invalid escape '\\q'"},
      {"x = \"\\u12\"", "invalid \\u escape"},
      {"x = \"\\uD800\"", "invalid Unicode code point"},
      {"x = [1,,2]", "expected a value, found ',2]'"},
      {"x = [1 2]", "expected ',' or ']'"},
      {"x = ]", "expected a value"},
      {"= 1", "expected a key"},
      {"[]", "expected a table name"},
      {"[a.]", "expected a table name"},
      {"[a", "expected ']'"},
      {"[a] x = 1", "unexpected text after table header [a]"},
      {"x = 1\x01", "control character U+0001"},
      {"x = \"a\x7F\"", "control character U+007F"},
      {"x = 1\r2", "carriage return"},
      {"x = \"\xC3\"", "UTF-8"},
      {"x = \"\xC0\x80\"", "UTF-8"},
      {"x = \"\xED\xA0\x80\"", "UTF-8"},
      {"# \xFF", "UTF-8"},
  };
  for (const auto& [line, expected] : cases) {
    std::string error = ParseError("# first\n[s]\n" + line + "\n");
    EXPECT_EQ(error.rfind("t.toml:3: ", 0), 0u) << line << " -> " << error;
    EXPECT_NE(error.find(expected), std::string::npos) << line << " -> " << error;
    EXPECT_EQ(error.find("unsupported"), std::string::npos) << line << " -> " << error;
  }
}

TEST(TomlTest, DuplicateKeysNameBothLines) {
  std::string error = ParseError("[net]\nlisten = 1\n\nlisten = 2\n");
  EXPECT_EQ(error, "t.toml:4: duplicate key 'net.listen' (first defined at line 2)");
  error = ParseError("[a]\nx = 1\n[b]\ny = 2\n[a]\nz = 3\n");
  EXPECT_EQ(error, "t.toml:5: duplicate table [a] (first defined at line 1)");
  EXPECT_EQ(ParseError("[a]\nx = 1\n[b]\nx = 1\n"), "");
  EXPECT_EQ(ParseError("[a.b]\nx = 1\n[a]\ny = 1\n"), "");
}

TEST(TomlTest, KeysAndTablesMayNotOverlap) {
  std::string error = ParseError("net = 1\n[net]\nx = 2\n");
  EXPECT_EQ(error, "t.toml:2: table [net] conflicts with key 'net' defined at line 1");
  error = ParseError("[a]\nb = 1\n[a.b.c]\n");
  EXPECT_EQ(error, "t.toml:3: table [a.b.c] conflicts with key 'a.b' defined at line 2");
  error = ParseError("[a.b]\n[a]\nb = 1\n");
  EXPECT_EQ(error, "t.toml:3: key 'a.b' conflicts with table [a.b] defined at line 1");
  error = ParseError("[a.b.c]\n[a]\nb = 1\n");
  EXPECT_EQ(error, "t.toml:3: key 'a.b' conflicts with table [a.b] defined at line 1");
}

TEST(TomlTest, UnterminatedStringsAndArraysNameTheLine) {
  EXPECT_EQ(ParseError("a = 1\nb = \"abc\nc = 2\n"),
            "t.toml:2: unterminated string (missing closing '\"')");
  EXPECT_EQ(ParseError("a = 1\nb = 'abc"), "t.toml:2: unterminated string (missing closing \"'\")");
  EXPECT_EQ(ParseError("a = \"abc\\"),
            "t.toml:1: unterminated string (a backslash at the end of "
            "a line is unsupported)");
  EXPECT_EQ(ParseError("a = 1\nb = [1,\n 2,\n"), "t.toml:2: unterminated array (missing ']')");
  EXPECT_EQ(ParseError("b = [[1, 2]"), "t.toml:1: unterminated array (missing ']')");
  std::string error = ParseError("a = 1\nb = [\"x\",\n  \"y\",\nc = 2\n");
  EXPECT_EQ(error.rfind("t.toml:4: invalid value 'c'", 0), 0u) << error;
  EXPECT_NE(error.find("in the array opened at line 2 (missing ']'?)"), std::string::npos) << error;
}

TEST(TomlTest, DeepNestingIsAnErrorNotACrash) {
  std::string deep = "x = " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  EXPECT_NE(ParseError(deep).find("t.toml:1: arrays nested more than"), std::string::npos);
  std::string ok = "x = " + std::string(20, '[') + std::string(20, ']') + "\n";
  EXPECT_EQ(ParseError(ok), "");
}

TEST(TomlTest, ParseTomlValue) {
  EXPECT_EQ(ParseTomlValue("12", "command line").integer, 12);
  EXPECT_EQ(ParseTomlValue("  \"a b\"  ", "command line").string, "a b");
  EXPECT_EQ(ParseTomlValue("['a', 'b']", "command line").array.size(), 2u);
  EXPECT_EQ(ParseTomlValue("[1,\n 2]", "command line").array.size(), 2u);
  EXPECT_THROW(ParseTomlValue("laser", "command line"), ConfigError);
  EXPECT_THROW(ParseTomlValue("127.0.0.1:7000", "command line"), ConfigError);
  EXPECT_THROW(ParseTomlValue("1 2", "command line"), ConfigError);
  EXPECT_THROW(ParseTomlValue("", "command line"), ConfigError);
  try {
    ParseTomlValue("1 2", "command line");
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "command line");
    EXPECT_EQ(e.line(), 1);
    EXPECT_EQ(e.problem(), "unexpected text after the value: '2'");
  }
}

TEST(TomlTest, DescribeAndQuote) {
  Document doc = ParseToml(
      "s = 'la\"ser'\ni = 1_000\nf = 2e3\nb = true\na = [1, \"x\", [2.5]]\n"
      "long = \"" +
          std::string(200, 'z') + "\"\n",
      "t.toml");
  EXPECT_EQ(Describe(Get(doc, "s")), "string \"la\\\"ser\"");
  EXPECT_EQ(Describe(Get(doc, "i")), "integer 1_000");
  EXPECT_EQ(Describe(Get(doc, "f")), "float 2e3");
  EXPECT_EQ(Describe(Get(doc, "b")), "bool true");
  EXPECT_EQ(Describe(Get(doc, "a")), "array [1, \"x\", [2.5]]");
  EXPECT_LT(Describe(Get(doc, "long")).size(), 80u);
  EXPECT_NE(Describe(Get(doc, "long")).find("..."), std::string::npos);
  Value synthetic;
  synthetic.kind = Kind::kInteger;
  synthetic.integer = -5;
  EXPECT_EQ(Describe(synthetic), "integer -5");
  for (const std::string& s : {std::string("plain"),
                               std::string("q\"b\\n\nt\tc\x01\x7F"
                                           "e"),
                               std::string("\xC3\xA9"), std::string()}) {
    EXPECT_EQ(ParseTomlValue(QuoteString(s), "t").string, s) << QuoteString(s);
  }
  EXPECT_EQ(KindName(Kind::kArray), "array");
}

TEST(TomlTest, LoadTomlFile) {
  std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "ratem_toml_test";
  std::filesystem::create_directories(dir);
  std::filesystem::path path = dir / "laser.toml";
  {
    std::ofstream out(path, std::ios::binary);
    out << "[node]\nname = \"laser\"\nbogus\n";
  }
  try {
    LoadTomlFile(path.string());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ":3: ", 0), 0u) << e.what();
  }
  {
    std::ofstream out(path, std::ios::binary);
    out << "[node]\nname = \"laser\"\n";
  }
  Document doc = LoadTomlFile(path.string());
  EXPECT_EQ(doc.file, path.string());
  EXPECT_EQ(Get(doc, "node.name").string, "laser");

  std::string missing = (dir / "missing.toml").string();
  try {
    LoadTomlFile(missing);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), missing + ": cannot open: No such file or directory");
    EXPECT_EQ(e.file(), missing);
    EXPECT_EQ(e.line(), 0);
  }
  try {
    LoadTomlFile(dir.string());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir.string() + ": cannot", 0), 0u) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// Parses `text`; a ConfigError is fine, anything else fails the test. A
// successful parse must yield entries with plausible lines.
void ParseSurvives(const std::string& text) {
  try {
    Document doc = ParseToml(text, "fuzz.toml");
    int lines = 1 + static_cast<int>(std::count(text.begin(), text.end(), '\n'));
    for (const auto& [key, value] : doc.entries) {
      ASSERT_FALSE(key.empty());
      ASSERT_GE(value.line, 1);
      ASSERT_LE(value.line, lines);
    }
  } catch (const ConfigError& e) {
    ASSERT_EQ(std::string(e.what()).rfind("fuzz.toml:", 0), 0u) << e.what();
  } catch (const std::exception& e) {
    FAIL() << "unexpected exception " << e.what() << " for input " << testing::PrintToString(text);
  }
}

TEST(TomlFuzzTest, RandomBytesNeverCrash) {
  std::mt19937 rng(12345);
  const std::string alphabet = "[]=\"'#.,\\ \t\n\r-+_0123456789abcdeEfinux{}:";
  for (int round = 0; round < 4000; ++round) {
    std::size_t length = rng() % 64;
    std::string text;
    for (std::size_t k = 0; k < length; ++k) {
      if (round % 2 == 0) {
        text += static_cast<char>(rng() % 256);
      } else {
        text += alphabet[rng() % alphabet.size()];
      }
    }
    ParseSurvives(text);
    if (HasFatalFailure()) {
      return;
    }
  }
}

TEST(TomlFuzzTest, MutatedDocumentsNeverCrash) {
  const std::string valid =
      "# ratem node\n"
      "top = -1_000\n"
      "[node]\n"
      "name = \"laser \\u00e9\\n\"\n"
      "path = 'C:\\dir'\n"
      "[net.peers]\n"
      "list = [\n  \"127.0.0.1:7000\", # one\n  [1.5, -2e-3, true],\n]\n"
      "flag = false\n";
  ASSERT_EQ(ParseToml(valid, "fuzz.toml").entries.size(), 5u);
  std::mt19937 rng(777);
  for (int round = 0; round < 4000; ++round) {
    std::string text = valid;
    int mutations = 1 + static_cast<int>(rng() % 4);
    for (int m = 0; m < mutations; ++m) {
      std::size_t at = rng() % (text.size() + 1);
      switch (rng() % 4) {
        case 0:
          text.insert(text.begin() + static_cast<std::ptrdiff_t>(at), static_cast<char>(rng()));
          break;
        case 1:
          if (at < text.size()) {
            text.erase(at, 1 + rng() % 8);
          }
          break;
        case 2:
          if (at < text.size()) {
            text[at] = static_cast<char>(rng());
          }
          break;
        default:
          text = text.substr(0, at);
          break;
      }
    }
    ParseSurvives(text);
    if (HasFatalFailure()) {
      return;
    }
  }
}

}  // namespace
}  // namespace ratem::config
