#include "config/schema.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "common/options_error.h"

namespace ratem::config {
namespace {

enum class Metric { kEuclidean, kManhattan };

// A stand-in for an options struct with one field of every bindable type.
struct TestOptions {
  double alpha = 0.5;
  double scale = 3.0;
  int count = 7;
  bool verbose = false;
  std::string name = "default";
  std::vector<std::string> peers = {"a:1", "b:2"};
  Metric metric = Metric::kEuclidean;
};

// A schema bound to `options`, registering keys in a fixed order.
Schema MakeSchema(TestOptions& options) {
  Schema schema;
  schema.Bind("mapping.alpha", &options.alpha, "activity threshold, 0..1");
  schema.Bind("mapping.scale", &options.scale, "scale factor, dimensionless");
  schema.Bind("node.count", &options.count, "number of receptors");
  schema.Bind("node.verbose", &options.verbose, "log every event");
  schema.Bind("node.name", &options.name, "node name");
  schema.Bind("net.peers", &options.peers, "peer addresses, host:port");
  schema.BindCustom(
      "clustering.metric",
      [&options](const Value& value) {
        if (value.kind != Value::Kind::kString) {
          throw ConfigError("", 0, "expected a string, got " + Describe(value));
        }
        if (value.string == "euclidean") {
          options.metric = Metric::kEuclidean;
        } else if (value.string == "manhattan") {
          options.metric = Metric::kManhattan;
        } else {
          throw OptionsError("clustering.metric", "must be \"euclidean\" or \"manhattan\" (got \"" +
                                                      value.string + "\")");
        }
      },
      "distance metric", "\"euclidean\" | \"manhattan\"", "\"euclidean\"");
  return schema;
}

// The message of the ConfigError that applying `text` as laser.toml throws.
std::string ApplyError(const std::string& text) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  try {
    schema.ApplyToml(text, "laser.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// The message of the ConfigError that the override --key=value throws.
std::string OverrideError(const std::string& key, const std::string& value) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  try {
    schema.ApplyOverride(key, value);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(SchemaTest, AppliesFileValuesToFields) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  schema.ApplyToml(
      "[mapping]\nalpha = 0.25\nscale = 2\n"
      "[node]\ncount = -3\nverbose = true\nname = \"laser\"\n"
      "[net]\npeers = [\"127.0.0.1:7000\"]\n"
      "[clustering]\nmetric = \"manhattan\"\n",
      "laser.toml");
  EXPECT_DOUBLE_EQ(options.alpha, 0.25);
  EXPECT_DOUBLE_EQ(options.scale, 2.0);
  EXPECT_EQ(options.count, -3);
  EXPECT_TRUE(options.verbose);
  EXPECT_EQ(options.name, "laser");
  EXPECT_EQ(options.peers, std::vector<std::string>{"127.0.0.1:7000"});
  EXPECT_EQ(options.metric, Metric::kManhattan);
}

TEST(SchemaTest, KeysAbsentFromTheFileKeepTheirValues) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  schema.ApplyToml("[node]\ncount = 9\n", "laser.toml");
  EXPECT_EQ(options.count, 9);
  EXPECT_DOUBLE_EQ(options.alpha, 0.5);
  EXPECT_EQ(options.name, "default");
  EXPECT_EQ(options.peers, (std::vector<std::string>{"a:1", "b:2"}));
}

TEST(SchemaTest, WrongTypesAreNamedByKeyAndLine) {
  EXPECT_EQ(ApplyError("[node]\n\ncount = 1.5\n"),
            "laser.toml:3: key 'node.count': expected an integer, got float 1.5");
  EXPECT_EQ(ApplyError("[mapping]\nalpha = \"high\"\n"),
            "laser.toml:2: key 'mapping.alpha': expected a float, got string \"high\"");
  EXPECT_EQ(ApplyError("[node]\nverbose = 1\n"),
            "laser.toml:2: key 'node.verbose': expected a bool (true or false), got integer 1");
  EXPECT_EQ(ApplyError("[node]\nname = 5\n"),
            "laser.toml:2: key 'node.name': expected a string, got integer 5");
  EXPECT_EQ(ApplyError("[net]\npeers = \"x:1\"\n"),
            "laser.toml:2: key 'net.peers': expected an array of strings, got string \"x:1\"");
  EXPECT_EQ(ApplyError("[net]\npeers = [\"x:1\", 2]\n"),
            "laser.toml:2: key 'net.peers': expected an array of strings, got array [\"x:1\", 2] "
            "with element integer 2");
  EXPECT_EQ(ApplyError("[node]\ncount = 3000000000\n"),
            "laser.toml:2: key 'node.count': integer 3000000000 out of range (-2147483648 to "
            "2147483647)");
}

TEST(SchemaTest, CustomParserErrorsAreLocated) {
  EXPECT_EQ(ApplyError("[clustering]\nmetric = \"cosine\"\n"),
            "laser.toml:2: key 'clustering.metric': clustering.metric: must be \"euclidean\" or "
            "\"manhattan\" (got \"cosine\")");
  EXPECT_EQ(ApplyError("[clustering]\nmetric = 3\n"),
            "laser.toml:2: key 'clustering.metric': expected a string, got integer 3");
}

TEST(SchemaTest, UnknownKeyNamesKeyFileAndLine) {
  EXPECT_EQ(ApplyError("[net]\n# comment\nlisen = 1\n"), "laser.toml:3: unknown key 'net.lisen'");
  EXPECT_EQ(ApplyError("[node]\nnmae = \"x\"\n"),
            "laser.toml:2: unknown key 'node.nmae' (did you mean 'node.name'?)");
  EXPECT_EQ(ApplyError("top = 1\n"), "laser.toml:1: unknown key 'top'");
}

TEST(SchemaTest, OverridesWinOverFileValues) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  schema.ApplyToml("[node]\ncount = 4\nname = \"file\"\n[mapping]\nalpha = 0.1\n", "f");
  schema.ApplyOverride("node.count", "11");
  schema.ApplyOverride("node.name", "cli");
  schema.ApplyOverride("mapping.alpha", "1");
  schema.ApplyOverride("node.verbose", "true");
  EXPECT_EQ(options.count, 11);
  EXPECT_EQ(options.name, "cli");
  EXPECT_DOUBLE_EQ(options.alpha, 1.0);
  EXPECT_TRUE(options.verbose);
  schema.ApplyOverride("node.count", "-2");
  EXPECT_EQ(options.count, -2);
  schema.ApplyOverride("mapping.scale", "2.5e-1");
  EXPECT_DOUBLE_EQ(options.scale, 0.25);
}

TEST(SchemaTest, StringOverridesMayBeBare) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  schema.ApplyOverride("node.name", "laser");
  EXPECT_EQ(options.name, "laser");
  schema.ApplyOverride("node.name", "\"quoted # name\"");
  EXPECT_EQ(options.name, "quoted # name");
  schema.ApplyOverride("node.name", "123");
  EXPECT_EQ(options.name, "123");
  schema.ApplyOverride("node.name", "");
  EXPECT_EQ(options.name, "");
  schema.ApplyOverride("node.name", "1979-05-27");
  EXPECT_EQ(options.name, "1979-05-27");
  schema.ApplyOverride("node.name", "a = b");
  EXPECT_EQ(options.name, "a = b");
  schema.ApplyOverride("net.peers", "127.0.0.1:7000");
  EXPECT_EQ(options.peers, std::vector<std::string>{"127.0.0.1:7000"});
  schema.ApplyOverride("clustering.metric", "manhattan");
  EXPECT_EQ(options.metric, Metric::kManhattan);
}

TEST(SchemaTest, RepeatedListOverridesAppend) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  schema.ApplyToml("[net]\npeers = [\"file:1\", \"file:2\"]\n", "f");
  EXPECT_EQ(options.peers, (std::vector<std::string>{"file:1", "file:2"}));
  schema.ApplyOverride("net.peers", "127.0.0.1:7000");
  EXPECT_EQ(options.peers, std::vector<std::string>{"127.0.0.1:7000"});
  schema.ApplyOverride("net.peers", "127.0.0.1:7001");
  schema.ApplyOverride("net.peers", "[\"h:1\", 'h:2']");
  EXPECT_EQ(options.peers,
            (std::vector<std::string>{"127.0.0.1:7000", "127.0.0.1:7001", "h:1", "h:2"}));
}

TEST(SchemaTest, OverrideErrorsNameTheKey) {
  EXPECT_EQ(OverrideError("node.count", "many"),
            "command line: key 'node.count': expected a value of type integer, got 'many'");
  EXPECT_EQ(OverrideError("node.count", "2.5"),
            "command line: key 'node.count': expected an integer, got float 2.5");
  EXPECT_EQ(OverrideError("node.count", "1\nnode.verbose = true"),
            "command line: key 'node.count': expected a value of type integer, got "
            "'1\nnode.verbose = true'");
  EXPECT_EQ(OverrideError("mapping.alpha", "high"),
            "command line: key 'mapping.alpha': expected a value of type float, got 'high'");
  EXPECT_EQ(OverrideError("mapping.alpha", "nan"),
            "command line: key 'mapping.alpha': expected a value of type float, got 'nan'");
  EXPECT_EQ(OverrideError("node.verbose", "yes"),
            "command line: key 'node.verbose': expected a value of type bool, got 'yes'");
  EXPECT_EQ(OverrideError("net.peers", "[1]"),
            "command line: key 'net.peers': expected an array of strings, got array [1] with "
            "element integer 1");
  EXPECT_EQ(OverrideError("clustering.metric", "cosine"),
            "command line: key 'clustering.metric': clustering.metric: must be \"euclidean\" or "
            "\"manhattan\" (got \"cosine\")");
  EXPECT_EQ(OverrideError("net.lisen", "1"), "command line: unknown key 'net.lisen'");
  EXPECT_EQ(OverrideError("node.nam", "x"),
            "command line: unknown key 'node.nam' (did you mean 'node.name'?)");
}

TEST(SchemaTest, KeysListsRegistrationOrderTypesAndDefaults) {
  TestOptions options;
  options.alpha = 0.1;
  Schema schema = MakeSchema(options);
  options.alpha = 0.9;
  std::vector<Schema::KeyInfo> keys = schema.Keys();
  ASSERT_EQ(keys.size(), 7u);
  const std::vector<std::vector<std::string>> expected = {
      {"mapping.alpha", "float", "0.1", "activity threshold, 0..1"},
      {"mapping.scale", "float", "3.0", "scale factor, dimensionless"},
      {"node.count", "integer", "7", "number of receptors"},
      {"node.verbose", "bool", "false", "log every event"},
      {"node.name", "string", "\"default\"", "node name"},
      {"net.peers", "array of strings", "[\"a:1\", \"b:2\"]", "peer addresses, host:port"},
      {"clustering.metric", "\"euclidean\" | \"manhattan\"", "\"euclidean\"", "distance metric"},
  };
  for (std::size_t k = 0; k < keys.size(); ++k) {
    EXPECT_EQ(keys[k].key, expected[k][0]);
    EXPECT_EQ(keys[k].type, expected[k][1]);
    EXPECT_EQ(keys[k].default_text, expected[k][2]);
    EXPECT_EQ(keys[k].help, expected[k][3]);
  }
}

TEST(SchemaTest, DefaultTextsParseBackToTheDefaults) {
  TestOptions options;
  options.alpha = 1e-5;
  options.name = "a \"b\"\n";
  Schema schema = MakeSchema(options);
  for (const Schema::KeyInfo& info : schema.Keys()) {
    TestOptions copy;
    Schema other = MakeSchema(copy);
    EXPECT_NO_THROW(other.ApplyOverride(info.key, info.default_text)) << info.key;
    if (info.key == "mapping.alpha") {
      EXPECT_DOUBLE_EQ(copy.alpha, 1e-5);
    }
    if (info.key == "node.name") {
      EXPECT_EQ(copy.name, options.name);
    }
  }
}

TEST(SchemaTest, HasAndBindingErrors) {
  TestOptions options;
  Schema schema = MakeSchema(options);
  EXPECT_TRUE(schema.Has("node.count"));
  EXPECT_FALSE(schema.Has("node"));
  EXPECT_FALSE(schema.Has("node.count.x"));
  double other = 0;
  EXPECT_THROW(schema.Bind("node.count", &other, "twice"), std::logic_error);
  EXPECT_THROW(schema.Bind("bad key", &other, "space"), std::logic_error);
  EXPECT_THROW(schema.Bind("a..b", &other, "empty part"), std::logic_error);
  EXPECT_THROW(schema.Bind("a.b", static_cast<double*>(nullptr), "null"), std::logic_error);
  EXPECT_THROW(schema.BindCustom("a.c", nullptr, "no parser", "x"), std::logic_error);
}

}  // namespace
}  // namespace ratem::config
