# Example configurations shipped with ratem.
install(FILES sim-paper.toml DESTINATION share/ratem/config)
