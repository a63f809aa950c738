// libFuzzer target: any config text is applied to ratemd's whole schema, or
// refused with a ConfigError naming file and line.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "config/schema.h"
#include "daemon_options.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  ratem::daemon::DaemonOptions options;
  ratem::config::Schema schema;
  ratem::daemon::BindDaemonOptions(schema, &options);
  try {
    schema.ApplyToml(text, "fuzz.toml");
  } catch (const ratem::config::ConfigError&) {
  }
  return 0;
}
