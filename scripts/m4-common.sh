# Shared by scripts/m4-bench, scripts/m4-memory and scripts/test.d/2x-m4-*: builds the images of
# firmware/m4 for thumbv7em-none-eabihf and finds the llvm tools of the rustup sysroot.
# Source it; it defines M4_DIR, m4_build IMAGE... (prints nothing, fails loudly), m4_elf IMAGE,
# and m4_llvm TOOL (path of llvm-size / llvm-nm from the llvm-tools component).
M4_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
M4_DIR="$M4_ROOT/firmware/m4"
M4_TARGET=thumbv7em-none-eabihf

m4_target_dir() {
  (cd "$M4_DIR" && cargo metadata --no-deps --format-version 1 |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
}

# m4_build IMAGE...: release build (cargo reads firmware/m4/.cargo/config.toml from there).
m4_build() {
  local args=()
  for b in "$@"; do args+=(--bin "$b"); done
  # Plain rustc: scripts/test's clippy wrapper (no MIR optimisations) would change what the
  # benchmarks count.
  (cd "$M4_DIR" && env -u RUSTC_WORKSPACE_WRAPPER -u CLIPPY_ARGS \
    cargo build --quiet --release --target "$M4_TARGET" "${args[@]}")
}

m4_elf() {
  echo "$(m4_target_dir)/$M4_TARGET/release/$1"
}

m4_llvm() {
  local tool
  tool="$(rustc --print sysroot)/lib/rustlib/$(rustc -vV | sed -n 's/^host: //p')/bin/$1"
  if [ ! -x "$tool" ]; then
    echo "ERROR: $1 not found at $tool; run scripts/setup (rustup component add llvm-tools)" >&2
    return 1
  fi
  echo "$tool"
}
