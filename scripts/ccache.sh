# Sourced by the build scripts: compiles through ccache (from Debian, its
# cache in ~/.cache/ccache, outside the repo) where it is installed, so that a
# fresh clone at any path reuses what an earlier build compiled. CMake reads
# the launcher when it first configures a build directory.
if command -v ccache >/dev/null; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
  export CCACHE_BASEDIR="$PWD"
  export CCACHE_NOHASHDIR=true
fi
