#!/usr/bin/env bash
# The viewer layer of `cargo xtask verify`: the renderer's pure functions under node's
# test runner, then the pages `spacetime view` writes, driven in headless chromium.
# Installs what it needs where it can (Debian's chromium through apt-get, playwright-core
# and pngjs from the npm registry into target/viewer-node); where it cannot, it says so
# and skips (exit 0), as the issue of the viewer asks.
set -euo pipefail
cd "$(dirname "$0")/../../../.."

skip() {
    echo "viewer layer SKIPPED: $1"
    exit 0
}

command -v node >/dev/null && command -v npm >/dev/null || skip "no node and npm on this machine"
node --test crates/viz/viewer/tests/unit.test.cjs > target/viewer-unit.log 2>&1 || { cat target/viewer-unit.log; exit 1; }
grep -E "^# (pass|fail)" target/viewer-unit.log | tr '\n' ' '; echo "(node --test viewer.js)"

browser=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$browser" ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing Debian's chromium (apt-get) for the browser test"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q chromium >/dev/null 2>&1 || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null 2>&1; } || true
fi
[ -x "$browser" ] || skip "no chromium at $browser, and apt-get could not install it (as root: apt-get install chromium)"

modules=target/viewer-node/node_modules
if [ ! -d "$modules/playwright-core" ] || [ ! -d "$modules/pngjs" ]; then
    mkdir -p target/viewer-node
    [ -f target/viewer-node/package.json ] || echo '{"private": true}' > target/viewer-node/package.json
    (cd target/viewer-node && npm install --no-audit --no-fund --silent playwright-core@1.64 pngjs@7) ||
        skip "npm could not install playwright-core and pngjs"
fi

cargo build --quiet --package spacetime-cli
bin=target/debug/spacetime
work=target/viewer-test
rm -rf "$work"
mkdir -p "$work"
"$bin" fixture bending-bar --frames 12 --out "$work/bend" >/dev/null
"$bin" view "$work/bend" --out "$work/single.html" >/dev/null
# The demo's viewer: the bending bar beside its 3D+t edit (key frame 4 of 9).
"$bin" demo --out "$work/demo" >/dev/null
cp "$work/demo/view.html" "$work/compare.html"
CHROMIUM="$browser" NODE_PATH="$modules" node crates/viz/viewer/tests/browser.cjs "$work"
