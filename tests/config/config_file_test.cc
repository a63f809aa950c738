// Config files as users write them, read by toml++ through Schema::ApplyToml
// and ApplyFile: every TOML type a key takes, tables in every spelling, and
// for every mistake a message that names the file, the line and the key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "config/schema.h"

namespace ratem::config {
namespace {

using Kind = Value::Kind;

struct Fields {
  std::string name = "default";
  int count = 7;
  double scale = 1.0;
  bool verbose = false;
  std::vector<std::string> peers = {"a:1"};
  double c_l = 0.5;
  Value raw;                       // the last value of raw.value
  std::vector<std::string> order;  // the keys of [order] in the order applied
};

Schema MakeSchema(Fields& f) {
  Schema schema;
  schema.Bind("node.name", &f.name, "name");
  schema.Bind("node.count", &f.count, "count");
  schema.Bind("node.scale", &f.scale, "scale");
  schema.Bind("node.verbose", &f.verbose, "verbose");
  schema.Bind("net.peers", &f.peers, "peers");
  schema.Bind("mapping.fusion.c_l", &f.c_l, "a key two tables deep");
  schema.BindCustom(
      "raw.value", [&f](const Value& v) { f.raw = v; }, "any value", "any");
  for (const char* key : {"order.z", "order.a", "order.m"}) {
    schema.BindCustom(
        key, [&f, key](const Value&) { f.order.push_back(key); }, "records its turn", "any");
  }
  return schema;
}

// The message of the ConfigError that applying `text` as t.toml throws, or
// "" if it applies.
std::string Error(const std::string& text) {
  Fields f;
  Schema schema = MakeSchema(f);
  try {
    schema.ApplyToml(text, "t.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// The Value that `raw.value = <toml>` gives a key's parser.
Value Raw(const std::string& toml) {
  Fields f;
  Schema schema = MakeSchema(f);
  schema.ApplyToml("[raw]\nvalue = " + toml + "\n", "t.toml");
  return f.raw;
}

TEST(ConfigFileTest, EveryTypeReachesItsField) {
  Fields f;
  Schema schema = MakeSchema(f);
  schema.ApplyToml(
      "[node]\n"
      "name = \"laser \\\"one\\\"\"\n"
      "count = -12\n"
      "scale = 2\n"
      "verbose = true\n"
      "[net]\n"
      "peers = [\"127.0.0.1:7000\", '127.0.0.1:7001']\n"
      "[mapping.fusion]\n"
      "c_l = 0.25\n",
      "t.toml");
  EXPECT_EQ(f.name, "laser \"one\"");
  EXPECT_EQ(f.count, -12);
  EXPECT_DOUBLE_EQ(f.scale, 2.0);  // an integer is a float, too
  EXPECT_TRUE(f.verbose);
  EXPECT_EQ(f.peers, (std::vector<std::string>{"127.0.0.1:7000", "127.0.0.1:7001"}));
  EXPECT_DOUBLE_EQ(f.c_l, 0.25);
}

TEST(ConfigFileTest, TomlSpellingsOfValues) {
  EXPECT_EQ(Raw("\"a\\tb\\\\c\\n\"").string, "a\tb\\c\n");
  EXPECT_EQ(Raw("'C:\\dir\\\"x\"'").string, "C:\\dir\\\"x\"");
  EXPECT_EQ(Raw("\"\\u00e9\\U0001F600\"").string, "\xC3\xA9\xF0\x9F\x98\x80");
  EXPECT_EQ(Raw("\"caf\xC3\xA9\"").string, "caf\xC3\xA9");
  EXPECT_EQ(Raw("\"\"\"\nmulti\nline\"\"\"").string, "multi\nline");
  EXPECT_EQ(Raw("''").string, "");
  EXPECT_EQ(Raw("1_000_000").integer, 1000000);
  EXPECT_EQ(Raw("+3").integer, 3);
  EXPECT_EQ(Raw("0x1F").integer, 31);
  EXPECT_EQ(Raw("9223372036854775807").integer, std::numeric_limits<std::int64_t>::max());
  EXPECT_EQ(Raw("-9223372036854775808").integer, std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(Raw("1.5").kind, Kind::kFloat);
  EXPECT_DOUBLE_EQ(Raw("-2e-3").number, -2e-3);
  EXPECT_DOUBLE_EQ(Raw("6.25E+2").number, 625.0);
  EXPECT_DOUBLE_EQ(Raw("1_0.2_5").number, 10.25);
  EXPECT_EQ(Raw("false").kind, Kind::kBool);
  EXPECT_FALSE(Raw("false").boolean);
  EXPECT_EQ(Raw("12").kind, Kind::kInteger);
  EXPECT_EQ(Raw("\"12\"").kind, Kind::kString);
}

TEST(ConfigFileTest, Arrays) {
  Value nested = Raw("[[1, 2], [], [\"a\", [true]]]");
  ASSERT_EQ(nested.kind, Kind::kArray);
  ASSERT_EQ(nested.array.size(), 3u);
  EXPECT_EQ(nested.array[0].array[1].integer, 2);
  EXPECT_TRUE(nested.array[1].array.empty());
  EXPECT_TRUE(nested.array[2].array[1].array[0].boolean);
  Value mixed = Raw("[1, 2.5, \"x\", false]");
  ASSERT_EQ(mixed.array.size(), 4u);
  EXPECT_EQ(mixed.array[1].kind, Kind::kFloat);
  EXPECT_EQ(mixed.array[2].string, "x");

  Fields f;
  Schema schema = MakeSchema(f);
  schema.ApplyToml(
      "[net]\n"
      "peers = [\n"
      "  \"127.0.0.1:7000\",  # first\n"
      "\n"
      "  # a comment line\n"
      "  '127.0.0.1:7001',\n"
      "]\n"
      "[node]\n"
      "count = 3\n",
      "t.toml");
  EXPECT_EQ(f.peers, (std::vector<std::string>{"127.0.0.1:7000", "127.0.0.1:7001"}));
  EXPECT_EQ(f.count, 3);
  schema.ApplyToml("[net]\npeers = []\n", "t.toml");
  EXPECT_TRUE(f.peers.empty());
}

TEST(ConfigFileTest, EverySpellingOfATableNamesTheSameKey) {
  for (const std::string text : {
           "[mapping.fusion]\nc_l = 0.75\n",
           "mapping.fusion.c_l = 0.75\n",
           "[mapping]\nfusion.c_l = 0.75\n",
           "[mapping]\nfusion = { c_l = 0.75 }\n",
           "mapping = { fusion = { c_l = 0.75 } }\n",
           "[ mapping . fusion ]  # comment\nc_l = 0.75\n",
       }) {
    Fields f;
    Schema schema = MakeSchema(f);
    schema.ApplyToml(text, "t.toml");
    EXPECT_DOUBLE_EQ(f.c_l, 0.75) << text;
  }
  EXPECT_EQ(Error("[mapping.fusion]\nc_m = 1\n"),
            "t.toml:2: unknown key 'mapping.fusion.c_m' (did you mean 'mapping.fusion.c_l'?)");
  EXPECT_EQ(Error("[node]\nscale = 1\n\n[mapping]\nfusion = { c_l = 1, c_x = 2 }\n"),
            "t.toml:5: unknown key 'mapping.fusion.c_x' (did you mean 'mapping.fusion.c_l'?)");
}

TEST(ConfigFileTest, KeysApplyInFileOrder) {
  Fields f;
  Schema schema = MakeSchema(f);
  schema.ApplyToml("[order]\nz = 1\na = 2\nm = 3\n", "t.toml");
  EXPECT_EQ(f.order, (std::vector<std::string>{"order.z", "order.a", "order.m"}));
  // The first mistake in the file is the one reported.
  EXPECT_EQ(Error("[node]\nverbose = 1\n[net]\nlisen = 2\n"),
            "t.toml:2: key 'node.verbose': expected a bool (true or false), got integer 1");
}

TEST(ConfigFileTest, CommentsBlankLinesCrlfAndBom) {
  Fields f;
  Schema schema = MakeSchema(f);
  schema.ApplyToml(
      "# header comment\r\n"
      "\r\n"
      "   \t\r\n"
      "[node]   # a table\r\n"
      "count = 1 # trailing\r\n"
      "name = \"# not a comment\"\r\n"
      "\tscale=2.5",
      "t.toml");
  EXPECT_EQ(f.count, 1);
  EXPECT_EQ(f.name, "# not a comment");
  EXPECT_DOUBLE_EQ(f.scale, 2.5);
  schema.ApplyToml("\xEF\xBB\xBF[node]\ncount = 4\n", "t.toml");
  EXPECT_EQ(f.count, 4);
  schema.ApplyToml("", "t.toml");
  EXPECT_EQ(Error("# one\r\n[node]\r\n\r\ncount = \"x\"\r\n"),
            "t.toml:4: key 'node.count': expected an integer, got string \"x\"");
}

TEST(ConfigFileTest, SyntaxErrorsNameFileLineAndKey) {
  // The mistake is on line 3, in the value of node.x.
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"x = laser", "could not determine value type 'laser' (strings must be quoted)"},
      {"x = True", "expected 'true'"},
      {"x =", "expected value"},
      {"x = # comment", "expected value"},
      {"x 1", "expected '='"},
      {"x = 1 2", "expected a comment or whitespace, saw '2'"},
      {"x = \"a\" \"b\"", "expected a comment or whitespace"},
      {"x = 007", "leading zero"},
      {"x = 1__0", "underscores"},
      {"x = 1.", "expected decimal digit"},
      {"x = .5", "floating-point"},
      {"x = \"\\q\"", "escape sequence '\\q'"},
      {"x = \"\\uD800\"", "surrogates"},
      {"x = [1,,2]", "expected value or closing ']'"},
      {"x = [1 2]", "expected comma or closing ']'"},
      {"x = \"abc", "(a string without its closing quote?)"},
      {"x = 9223372036854775808", "not representable in 64 bits"},
      {"x = 1e999", "'1e999'"},
      {"x = 1\x01", "'\\u0001'"},
      {"x = \"\xC3\"", "utf-8"},
      {"x = 1\r2", "'\\r'"},
      {"x = { a = 1", "inline table"},
  };
  for (const auto& [line, expected] : cases) {
    std::string error = Error("# first\n[node]\n" + line + "\n");
    EXPECT_EQ(error.rfind("t.toml:3: key 'node.x': ", 0), 0u) << line << " -> " << error;
    EXPECT_NE(error.find(expected), std::string::npos) << line << " -> " << error;
  }
  // Lines without a key name the line.
  for (const std::string line : {"[a", "[a] x = 1", "[]", "= 1", "# \xFF"}) {
    std::string error = Error("# first\n[node]\n" + line + "\n");
    EXPECT_EQ(error.rfind("t.toml:3: ", 0), 0u) << line << " -> " << error;
    EXPECT_EQ(error.find("key '"), std::string::npos) << line << " -> " << error;
  }
}

TEST(ConfigFileTest, RedefinitionsNameBothLines) {
  EXPECT_EQ(Error("[net]\nlisten = 1\n\nlisten = 2\n"),
            "t.toml:4: key 'net.listen': error while parsing key-value pair: cannot redefine "
            "existing integer 'listen' (first defined at line 2)");
  EXPECT_EQ(Error("[node]\ncount = 1\n[net]\npeers = []\n[node]\nname = \"x\"\n"),
            "t.toml:5: error while parsing table header: cannot redefine existing table 'node' "
            "(first defined at line 1)");
  EXPECT_EQ(Error("node = 1\n[node]\ncount = 2\n"),
            "t.toml:2: error while parsing table header: cannot redefine existing integer "
            "'node' as table (first defined at line 1)");
  std::string error = Error("[node]\ncount = 2\n[node.count]\n");
  EXPECT_EQ(error.rfind("t.toml:3: ", 0), 0u) << error;
  EXPECT_NE(error.find("(first defined at line 2)"), std::string::npos) << error;
  error = Error("[node]\nname = \"a\"\nname.first = \"b\"\n");
  EXPECT_EQ(error.rfind("t.toml:3: key 'node.name.first': ", 0), 0u) << error;
  // One table under another, and keys of the same name in two tables, are fine.
  EXPECT_EQ(Error("[mapping.fusion]\nc_l = 1\n[mapping]\n"), "");
  EXPECT_EQ(Error("[order]\nz = 1\n[raw]\nz = 1\n"), "t.toml:4: unknown key 'raw.z'");
}

TEST(ConfigFileTest, AnUnterminatedValueNamesTheKeyWhoseValueItIs) {
  std::string error = Error("[node]\ncount = 1\n[net]\npeers = [\"x\",\n  \"y\",\n");
  EXPECT_EQ(error.rfind("t.toml:", 0), 0u) << error;
  EXPECT_NE(error.find("key 'net.peers' (its value starts at line 4): "), std::string::npos)
      << error;
  error = Error("[net]\npeers = [\"x\",\n  \"y\",\ncount = 2\n");
  EXPECT_EQ(error.rfind("t.toml:4: key 'net.peers' (its value starts at line 2): ", 0), 0u)
      << error;
  EXPECT_NE(error.find("'count' (a missing ']' above?)"), std::string::npos) << error;
  error = Error("[net]\npeers = [\n  \"a\",\n  laser,\n]\n");
  EXPECT_EQ(error.rfind("t.toml:4: key 'net.peers' (its value starts at line 2): ", 0), 0u)
      << error;
  EXPECT_NE(error.find("'laser' (strings must be quoted)"), std::string::npos) << error;
}

TEST(ConfigFileTest, UnknownKeysAndSectionsAreErrors) {
  EXPECT_EQ(Error("[net]\n# comment\nlisen = 1\n"), "t.toml:3: unknown key 'net.lisen'");
  EXPECT_EQ(Error("[node]\nnmae = \"x\"\n"),
            "t.toml:2: unknown key 'node.nmae' (did you mean 'node.name'?)");
  EXPECT_EQ(Error("top = 1\n"), "t.toml:1: unknown key 'top'");
  EXPECT_EQ(Error("\"node.count\" = 1\n"),
            "t.toml:1: unknown key '\"node.count\"' (did you mean 'node.count'?)");
  EXPECT_EQ(Error("[[node]]\ncount = 1\n"), "t.toml:1: unknown key 'node'");
  // A section no key lies in is an error even when it is empty.
  EXPECT_EQ(Error("[node]\ncount = 1\n\n[bogus]\n"), "t.toml:4: unknown section [bogus]");
  EXPECT_EQ(Error("[nod]\n"), "t.toml:1: unknown section [nod] (did you mean [node]?)");
  EXPECT_EQ(Error("[node]\nx = {}\n"), "t.toml:2: unknown section [node.x] (did you mean [node]?)");
  EXPECT_EQ(Error("[node]\n[mapping]\n[mapping.fusion]\n"), "");
}

TEST(ConfigFileTest, ValuesNoKeyTakesNameTheKey) {
  EXPECT_EQ(Error("[node]\ncount = 1979-05-27\n"),
            "t.toml:2: key 'node.count': expected a value of type integer, got date 1979-05-27");
  EXPECT_EQ(Error("[node]\nname = 07:32:00\n"),
            "t.toml:2: key 'node.name': expected a value of type string, got time 07:32:00");
  EXPECT_EQ(Error("[node]\nscale = inf\n"),
            "t.toml:2: key 'node.scale': expected a value of type float, got float inf (inf and "
            "nan are not accepted)");
  EXPECT_EQ(Error("[raw]\nvalue = [1.0, -nan]\n"),
            "t.toml:2: key 'raw.value': expected a value of type any, got array [ 1.0, nan ] (inf "
            "and nan are not accepted)");
  EXPECT_EQ(Error("[net]\npeers = [{ a = 1 }]\n"),
            "t.toml:2: key 'net.peers': expected a value of type array of strings, got array [ { "
            "a = 1 } ]");
  EXPECT_EQ(Error("[node.name]\n"),
            "t.toml:1: key 'node.name': expected a value of type string, got table {}");
}

TEST(ConfigFileTest, ApplyFileNamesThePath) {
  std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "ratem_config_file_test";
  std::filesystem::create_directories(dir);
  std::filesystem::path path = dir / "laser.toml";
  {
    std::ofstream out(path, std::ios::binary);
    out << "[node]\nname = \"laser\"\nbogus\n";
  }
  try {
    Fields f;
    MakeSchema(f).ApplyFile(path.string());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string() + ":3: key 'node.bogus': ", 0), 0u)
        << e.what();
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.line(), 3);
  }
  {
    std::ofstream out(path, std::ios::binary);
    out << "[node]\nname = \"laser\"\n";
  }
  Fields f;
  MakeSchema(f).ApplyFile(path.string());
  EXPECT_EQ(f.name, "laser");

  std::string missing = (dir / "missing.toml").string();
  try {
    MakeSchema(f).ApplyFile(missing);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), missing + ": cannot open: No such file or directory");
    EXPECT_EQ(e.line(), 0);
  }
  try {
    MakeSchema(f).ApplyFile(dir.string());
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir.string() + ": cannot", 0), 0u) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(ConfigFileTest, DescribeAndQuote) {
  EXPECT_EQ(Describe(Raw("'la\"ser'")), "string \"la\\\"ser\"");
  EXPECT_EQ(Describe(Raw("1_000")), "integer 1000");
  EXPECT_EQ(Describe(Raw("2e3")), "float 2000.0");
  EXPECT_EQ(Describe(Raw("true")), "bool true");
  EXPECT_EQ(Describe(Raw("[1, \"x\", [2.5]]")), "array [1, \"x\", [2.5]]");
  const std::string long_value = Describe(Raw("\"" + std::string(200, 'z') + "\""));
  EXPECT_LT(long_value.size(), 80u);
  EXPECT_NE(long_value.find("..."), std::string::npos);
  for (const std::string& s : {std::string("plain"),
                               std::string("q\"b\\n\nt\tc\x01\x7F"
                                           "e"),
                               std::string("\xC3\xA9"), std::string()}) {
    EXPECT_EQ(Raw(QuoteString(s)).string, s) << QuoteString(s);
  }
  EXPECT_EQ(KindName(Kind::kArray), "array");
}

// Applies `text`; a ConfigError naming fuzz.toml is fine, anything else
// fails the test.
void ApplySurvives(const std::string& text) {
  Fields f;
  Schema schema = MakeSchema(f);
  try {
    schema.ApplyToml(text, "fuzz.toml");
  } catch (const ConfigError& e) {
    ASSERT_EQ(std::string(e.what()).rfind("fuzz.toml", 0), 0u) << e.what();
    int lines = 1 + static_cast<int>(std::count(text.begin(), text.end(), '\n'));
    ASSERT_LE(e.line(), lines) << e.what();
  } catch (const std::exception& e) {
    FAIL() << "unexpected exception " << e.what() << " for input " << testing::PrintToString(text);
  }
}

TEST(ConfigFileFuzzTest, DeepNestingIsAnErrorNotACrash) {
  std::string deep = "[raw]\nvalue = " + std::string(100000, '[') + std::string(100000, ']') + "\n";
  EXPECT_EQ(Error(deep).rfind("t.toml:2: key 'raw.value': ", 0), 0u);
  EXPECT_EQ(Error("[raw]\nvalue = " + std::string(20, '[') + std::string(20, ']') + "\n"), "");
}

TEST(ConfigFileFuzzTest, RandomBytesNeverCrash) {
  std::mt19937 rng(12345);
  const std::string alphabet = "[]{}=\"'#.,\\ \t\n\r-+_0123456789abcdeEfinux:";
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
    ApplySurvives(text);
    if (HasFatalFailure()) {
      return;
    }
  }
}

TEST(ConfigFileFuzzTest, MutatedDocumentsNeverCrash) {
  const std::string valid =
      "# ratem node\n"
      "[node]\n"
      "name = \"laser \\u00e9\\n\"\n"
      "count = -1_000\n"
      "[net]\n"
      "peers = [\n  \"127.0.0.1:7000\", # one\n  'x',\n]\n"
      "[raw]\n"
      "value = [1.5, -2e-3, true, [\"a\"]]\n"
      "[mapping]\n"
      "fusion = { c_l = 0.5 }\n";
  ASSERT_EQ(Error(valid), "");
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
    ApplySurvives(text);
    if (HasFatalFailure()) {
      return;
    }
  }
}

}  // namespace
}  // namespace ratem::config
