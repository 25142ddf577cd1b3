#!/usr/bin/env bash
# Fuzzing the tool's inputs (materials, effects, scenes, packs, meshes, images) with cargo-fuzz.
#
#   bash scripts/fuzz.sh [TARGET...]        (default: every target; RUNS=1000000 each)
#
# Installs cargo-fuzz and the nightly toolchain if they are missing, seeds each target from the
# repository's own files (the library, the scenes, the bad-input corpora, a built pack), runs it
# for RUNS executions with a dictionary of the words its seeds use, minimises the corpus into
# fuzz/corpus/TARGET.tar.gz (committed; CI replays it on stable, fuzzing/tests/corpus.rs), and records
# the executions and the corpus size in book/src/reports/data/fuzz.tsv. A crash
# stops the script with the input under fuzz/artifacts/TARGET; once fixed, the input belongs in
# fuzz/regressions/TARGET.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-1000000}
MAX_LEN=65536 # bytes of one input; libFuzzer cuts longer seeds to it
TARGETS=${*:-material effect scene pack mesh image}

command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal

work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
seed() { # seed TARGET FILE...: copies each file into the target's seed folder, named by its hash
  local t=$1; shift; mkdir -p "$work/seeds/$t"
  for f in "$@"; do cp "$f" "$work/seeds/$t/$(sha1sum "$f" | cut -c1-16)"; done
}
words() { # a libFuzzer dictionary of the identifiers and punctuation of a target's seeds
  { cat "$work/seeds/$1"/* | grep -aoE '[A-Za-z_][A-Za-z0-9_]{2,}' | sort | uniq -c | sort -rn | awk 'NR <= 600 {print "\"" $2 "\""}'
    printf '%s\n' '"[["' '"]]"' '" = "' '"\"\"\""' '"{ "' '" }"' '"\x0A["' '"true"' '"-1e39"' '"1e39"' '"nan"' '"inf"'
  } > "$work/$1.dict"
}

for t in $TARGETS; do
  case $t in
    material) seed material $(find materials -name '*.toml' ! -name '*.effect.toml') $(find tests/bad_input -name '*.toml' ! -name '*.effect.toml' ! -name 'scene.toml'); words material ;;
    effect) seed effect $(find materials tests/effect_bad_input -name '*.effect.toml'); words effect ;;
    scene) seed scene $(find scenes tests/render_bad_input tests/render_bad_assets dsl/tests/scene_bad -name '*.toml' ! -path '*/materials/*'); words scene ;;
    pack)
      # The smallest material of the library alone makes a pack of a few kilobytes (two modules).
      mkdir -p "$work/tiny"; cp "$(find materials -name '*.toml' ! -name '*.effect.toml' -printf '%s %p\n' | sort -n | head -1 | cut -d' ' -f2)" "$work/tiny/"
      ./target/release/downpour build --materials "$work/tiny" --out "$work/tiny.pack" --cache "$work/cache" >/dev/null 2>&1
      head -c 2048 "$work/tiny.pack" > "$work/head.pack"
      seed pack "$work/tiny.pack" "$work/head.pack"
      printf '"DPOURPAK"\n"\\x03\\x02\\x23\\x07"\n"\\x04\\x00\\x00\\x00"\n"permutations"\n"layouts"\n"stages"\n"module"\n' > "$work/pack.dict" ;;
    mesh)
      seed mesh $(find scenes tests -name '*.obj' -size -64k)
      printf '%s\n' '"v "' '"vt "' '"vn "' '"f "' '"o "' '"g "' '"# metres_per_uv "' '"/"' '"//"' '"mtllib a.mtl"' '"usemtl a"' '"nan"' '"inf"' '"1e38"' '"-1e38"' '"\x0A"' > "$work/mesh.dict" ;;
    image)
      seed image $(find materials scenes tests -name '*.png' -size -64k | head -40)
      printf '%s\n' '"IHDR"' '"IDAT"' '"IEND"' '"PLTE"' '"tRNS"' '"gAMA"' '"sBIT"' '"\x00\x00\x00\x00"' '"\xff\xff\xff\xff"' > "$work/image.dict" ;;
    *) echo "no fuzz target $t" >&2; exit 1 ;;
  esac
  # The committed corpus is one compressed archive a target (thousands of small files).
  corpus=$work/corpus/$t; mkdir -p "$corpus"
  [ -f fuzz/corpus/$t.tar.gz ] && tar -xzf fuzz/corpus/$t.tar.gz -C "$corpus"
  log=$work/$t.log
  start=$(date +%s)
  commit=$(git describe --always --dirty --exclude '*')
  status=0
  cargo +nightly fuzz run --sanitizer none $t "$corpus" "$work/seeds/$t" -- \
    -runs=$RUNS -dict="$work/$t.dict" -timeout=10 -rss_limit_mb=4096 -max_len=$MAX_LEN \
    -print_final_stats=1 > "$log" 2>&1 || status=$?
  seconds=$(( $(date +%s) - start ))
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  if [ $status -ne 0 ]; then
    grep -v "^.\{400\}" "$log" | tail -30 >&2
    echo "fuzz target $t failed after $execs executions; the input is under fuzz/artifacts/$t" >&2
    exit 1
  fi
  # Keep only inputs that add coverage.
  cargo +nightly fuzz cmin --sanitizer none $t "$corpus" -- -rss_limit_mb=4096 -max_len=$MAX_LEN > "$work/$t.cmin.log" 2>&1
  files=$(find "$corpus" -type f | wc -l)
  mkdir -p fuzz/corpus
  # Sorted, without owners or times: the same corpus is the same bytes.
  tar -C "$corpus" --sort=name --owner=0 --group=0 --numeric-owner --mtime=@0 -cf - . | gzip -n -9 > fuzz/corpus/$t.tar.gz
  data=book/src/reports/data/fuzz.tsv
  ( # one row per target; runs of several targets at once take turns
    flock 9
    [ -f $data ] || printf 'target\texecutions\tseconds\tcorpus\tcommit\n' > $data
    grep -v "^$t	" $data > "$work/tsv" || true; mv "$work/tsv" $data
    printf '%s\t%s\t%s\t%s\t%s\n' $t $execs $seconds $files "$commit" >> $data
  ) 9> "${TMPDIR:-/tmp}/downpour-fuzz.lock"
  echo "$t: $execs executions in $seconds s, corpus $files inputs"
done
