# Example configurations shipped with ratem.
install(FILES sim-paper.toml DESTINATION share/ratem/config)
# ratemd examples: three daemons on one host (systemctl start ratemd@laser etc.
# reads /etc/ratem/<name>.toml; copy these there).
install(FILES laser.toml sonar.toml external.toml DESTINATION share/ratem/config)
