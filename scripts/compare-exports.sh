#!/usr/bin/env bash
# Checks that this calib's exports of earlier artefacts reproduce an earlier
# calib's: for every artefact OLD/<id>.json of a deploy-fixture folder written
# by that calib (build/tests/deploy/fixtures), exports it again at threshold
# 0.3 with this calib, compares the golden vectors (kGolden) and the tables
# with OLD/include/<id>.hpp line for line, and compiles the new header alone
# (C++17, -Wall -Wextra -Werror) to check GoldenMaxError() == 0. The
# constants of the embedded definitions (kProbabilityClip, kMinCalibratedVariance)
# are left out of the comparison: they moved into the header's detail namespace.
#   scripts/compare-exports.sh OLD_FIXTURES [CALIB]
set -euo pipefail
old=$1
calib=${2:-$(cd "$(dirname "$0")/.." && pwd)/build/bin/calib}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
same=0 differ=0
for artefact in "$old"/*.json; do
  id=$(basename "$artefact" .json)
  case "$id" in *.min) continue ;; esac
  [ -f "$old/include/$id.hpp" ] || continue
  "$calib" export --artefact "$artefact" --format c-header --threshold 0.3 --namespace "$id" \
    --out "$work/$id.hpp" > /dev/null
  # The golden vectors and every constexpr table: what the header computes with.
  sed -n '/^inline constexpr GoldenCase kGolden/,/^};/p; /^inline constexpr double k/p; /^    {/p' "$old/include/$id.hpp" \
    | grep -v 'kProbabilityClip\|kMinCalibratedVariance' > "$work/$id.old"
  sed -n '/^inline constexpr GoldenCase kGolden/,/^};/p; /^inline constexpr double k/p; /^    {/p' "$work/$id.hpp" \
    | grep -v 'kProbabilityClip\|kMinCalibratedVariance' > "$work/$id.new"
  printf '#include "%s.hpp"\n#include <cstdio>\nint main() { std::printf("%%.17g\\n", %s::GoldenMaxError()); return %s::GoldenMaxError() == 0.0 ? 0 : 1; }\n' \
    "$id" "$id" "$id" > "$work/$id.cpp"
  g++ -std=c++17 -O2 -ffp-contract=off -Wall -Wextra -Wpedantic -Werror -I "$work" "$work/$id.cpp" -o "$work/$id"
  err=$("$work/$id")
  if cmp -s "$work/$id.old" "$work/$id.new"; then
    same=$((same + 1)); echo "same   $id  ($(grep -c '^    {' "$work/$id.new") table rows, GoldenMaxError $err)"
  else
    differ=$((differ + 1)); echo "DIFFER $id"; diff "$work/$id.old" "$work/$id.new" | head -5
  fi
done
echo "$same headers reproduce the earlier tables and golden vectors, $differ differ"
[ "$differ" -eq 0 ]
