#include "world/world_config.h"

#include <string>
#include <utility>

#include "config/option_binding.h"

namespace ratem::config {

void BindWorldOptions(Schema& s, world::WorldOptions* o) {
  const auto bind = [&s, o](const std::string& field, auto member, std::string help) {
    const std::string key = "world." + field;
    s.Bind(key, &(o->*member), std::move(help));
    CheckWith(s, key, field, o, member, &world::Validate);
  };
  bind("seed", &world::WorldOptions::seed, "random seed; the run is deterministic for a seed");
  bind("duration_s", &world::WorldOptions::duration_s, "virtual seconds to simulate, >= 0");
  bind("laser_hz", &world::WorldOptions::laser_hz,
       "on-board laser scans per second (each period jitters +-10 %)");
  bind("sonar_hz", &world::WorldOptions::sonar_hz, "sonar ring readings per second");
  bind("external_hz", &world::WorldOptions::external_hz, "external laser scans per second");
  bind("laser_beams", &world::WorldOptions::laser_beams,
       "on-board laser beams over 180 degrees, [1, 4096]");
  bind("sonar_count", &world::WorldOptions::sonar_count, "sonars in the ring, [1, 4096]");
  bind("external_beams", &world::WorldOptions::external_beams,
       "external laser beams over 180 degrees, [1, 4096]");
  bind("laser_range_m", &world::WorldOptions::laser_range_m,
       "on-board laser range, metres, (0, 100]");
  bind("sonar_range_m", &world::WorldOptions::sonar_range_m, "sonar range, metres, (0, 100]");
  bind("external_range_m", &world::WorldOptions::external_range_m,
       "external laser range, metres, (0, 100]");
  bind("laser_noise_m", &world::WorldOptions::laser_noise_m,
       "on-board laser Gaussian range noise, metres, [0, 1]");
  bind("sonar_noise_m", &world::WorldOptions::sonar_noise_m,
       "sonar Gaussian range noise, metres, [0, 1]");
  bind("speed_mps", &world::WorldOptions::speed_mps,
       "the robot's nominal forward speed, m/s, (0, 2]");
  bind("external", &world::WorldOptions::external, "false: the external laser produces no samples");
}

}  // namespace ratem::config
