# Sourced by the scripts that take --bin DIR: without it, set up this
# machine and build, and use the build tree (bin=build).
r2d_default_bin() {
  bash tools/setup.sh
  bash tools/build.sh
  bin=build
}
