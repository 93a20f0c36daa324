#!/usr/bin/env bash
# Firmware tests: relay.ts and robot.ts under Node (>= 18) with a shim of the MakeCode APIs.
# Needs node and npm with the npm registry reachable once (typescript, pinned in
# package-lock.json, is the only dependency: it strips the types).
set -euo pipefail
cd "$(dirname "$0")"
if [ ! -d node_modules/typescript ]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
node --test test/*.test.js
