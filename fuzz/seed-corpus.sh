#!/bin/sh
# Build the fuzz corpora (fuzz/corpus/<target>/, not committed) from the shipped records
# and the small seeds in fuzz/seeds/. Record seeds get a leading 0x00 byte: each record
# target reads its options (units, dt) from the first byte, and 0 means the defaults.
set -eu
cd "$(dirname "$0")"
rec=../records
for t in at2 csv single eqsig config mcap mcap_report; do mkdir -p "corpus/$t"; done
prefix() { { printf '\000'; cat "$1"; } > "$2"; }
for f in "$rec"/*.AT2; do prefix "$f" "corpus/at2/$(basename "$f")"; done
prefix "$rec/elcentro.csv" corpus/csv/elcentro.csv
# El Centro's acceleration column as a single-column file and as an eqsig file.
tail -n +2 "$rec/elcentro.csv" | cut -d, -f2 > corpus/single/elcentro.txt.raw
prefix corpus/single/elcentro.txt.raw corpus/single/elcentro.txt
{ printf '%s 0.02\n' "$(wc -l < corpus/single/elcentro.txt.raw | tr -d ' ')"; cat corpus/single/elcentro.txt.raw; } > corpus/eqsig/elcentro.raw
prefix corpus/eqsig/elcentro.raw corpus/eqsig/elcentro.txt
rm corpus/single/elcentro.txt.raw corpus/eqsig/elcentro.raw
for f in seeds/*.toml; do cp "$f" corpus/config/; done
for f in seeds/*.csv; do prefix "$f" "corpus/csv/$(basename "$f")"; done
for f in seeds/*.txt; do prefix "$f" "corpus/eqsig/$(basename "$f")"; prefix "$f" "corpus/single/$(basename "$f")"; done
# Small MCAP files as eft writes them (a 0.1 s run at 100 Hz: a whole run, the comparison
# set, a streamed run, decimated and zstd-less), from the main workspace's release binary.
eft=${EFT:-../target/release/eft}
[ -x "$eft" ] || (cd .. && cargo build --release -p eft-cli)
for args in "--single" "" "--single --stream" "--single --decimate 3"; do
  name=$(printf '%s' "run$args" | tr -c 'a-z0-9' '-')
  # shellcheck disable=SC2086
  "$eft" run --record "$rec/elcentro.csv" --to 0.1 --rate 100 --substeps 1 $args \
    --out "corpus/mcap/$name.mcap" --force > /dev/null
done
cp corpus/mcap/*.mcap corpus/mcap_report/
echo "corpora in $(pwd)/corpus: $(find corpus -type f | wc -l) files"
