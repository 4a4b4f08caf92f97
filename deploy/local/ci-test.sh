#!/usr/bin/env bash
# CI test of deploy/local/render.sh: scenes/cornell.toml at 128x128 as 4 shards of 4 spp, 2 at a
# time with xargs -P, must merge to an EXR byte-identical to `luch render --spp 16` (but for the
# render time: deploy/image_cmp.py); a shard that fails makes render.sh exit 1 naming it, and
# --resume then renders only that shard and gives the same bytes.
#
#   deploy/local/ci-test.sh             # builds target/release/luch if needed
#   LUCH=/path/to/luch deploy/local/ci-test.sh
set -uo pipefail
cd "$(dirname "$0")/../.." || exit 1
SIZE=(--width 128 --height 128)
passed=0 failed=0
# same A B: the same bytes but for the render time that luch writes into every image
# (renderSeconds, the one field a merge and a one-process render differ in; deploy/image_cmp.py).
same() { python3 deploy/image_cmp.py "$1" "$2"; }
ok() { echo "local ci-test: ok: $*"; passed=$((passed + 1)); }
bad() { echo "local ci-test: FAILED: $*"; failed=$((failed + 1)); }

if [ -z "${LUCH:-}" ]; then
    cargo build --release -q || { echo "local ci-test: FAILED: cargo build --release"; exit 1; }
    LUCH=$PWD/target/release/luch
fi
"$LUCH" merge --help >/dev/null 2>&1 || { echo "local ci-test: FAILED: $LUCH has no 'merge' command"; exit 1; }
work=$(mktemp -d /tmp/luch-local-ci.XXXXXX)
"$LUCH" render scenes/cornell.toml --spp 16 "${SIZE[@]}" --quiet --out "$work/reference.exr" ||
    { echo "local ci-test: FAILED: the one-process render"; exit 1; }

# The comparison itself: a second one-process render is the same (its render time may differ);
# one with another seed is not.
if ! "$LUCH" render scenes/cornell.toml --spp 16 "${SIZE[@]}" --quiet --out "$work/again.exr" ||
    ! "$LUCH" render scenes/cornell.toml --spp 16 "${SIZE[@]}" --seed 1 --quiet --out "$work/seed1.exr"; then
    echo "local ci-test: FAILED: the one-process renders"
    exit 1
fi
if same "$work/reference.exr" "$work/again.exr" && ! same "$work/reference.exr" "$work/seed1.exr" >/dev/null; then
    ok "image_cmp.py: two one-process renders are the same but for renderSeconds, another seed is not"
else
    bad "image_cmp.py does not tell a re-render from another seed's"
fi

if deploy/local/render.sh --scene scenes/cornell.toml --shards 4 --spp 16 --jobs 2 \
    --out-dir "$work/a" --luch "$LUCH" -- "${SIZE[@]}" && same "$work/reference.exr" "$work/a/image.exr"; then
    ok "xargs -P 2 over 4 shards merges to the one-process render's bytes (but for renderSeconds)"
else
    bad "render.sh over 4 shards (files in $work/a)"
fi

# A luch that fails shard 3 while $flag exists.
flag=$work/fail-shard-3
touch "$flag"
cat >"$work/flaky-luch" <<FLAKY
#!/usr/bin/env bash
if [ -e '$flag' ]; then
    for a in "\$@"; do [ "\$a" = 3/4 ] && { echo "flaky-luch: shard 3 fails on purpose" >&2; exit 3; }; done
fi
exec '$LUCH' "\$@"
FLAKY
chmod +x "$work/flaky-luch"
log=$work/b.log
deploy/local/render.sh --scene scenes/cornell.toml --shards 4 --spp 16 --jobs 2 \
    --out-dir "$work/b" --luch "$work/flaky-luch" -- "${SIZE[@]}" >"$log" 2>&1
rc=$?
if [ $rc = 1 ] && grep -q "shards 3 failed" "$log" && [ ! -e "$work/b/image.exr" ]; then
    ok "a failed shard makes render.sh exit 1 naming it, with no image"
else
    bad "render.sh with a failing shard 3: exit $rc, output: $(cat "$log")"
fi
rm -f "$flag"
deploy/local/render.sh --scene scenes/cornell.toml --shards 4 --spp 16 --jobs 2 --resume \
    --out-dir "$work/b" --luch "$work/flaky-luch" -- "${SIZE[@]}" >"$log" 2>&1
rc=$?
if [ $rc = 0 ] && grep -q "1 of 4 shards to render" "$log" && same "$work/reference.exr" "$work/b/image.exr"; then
    ok "--resume renders only the failed shard and merges to the same bytes"
else
    bad "render.sh --resume: exit $rc, output: $(cat "$log")"
fi

if [ $failed = 0 ]; then rm -rf "$work"; else echo "local ci-test: files kept in $work"; fi
echo
echo "local: $passed passed, $failed failed"
[ $failed = 0 ]
