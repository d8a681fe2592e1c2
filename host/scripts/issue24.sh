#!/usr/bin/env bash
# Issue 24's failures, one line each: `bash host/scripts/issue24.sh BIN WORKDIR`.
# BIN is a metaprim binary, WORKDIR an empty scratch directory (removed first). Every command
# runs under `timeout`, with loopback addresses only; exit 124 means it was still running.
set -u
BIN=$(realpath "$1"); W=$2
rm -rf "$W"; mkdir -p "$W"; cd "$W" || exit 1
say() { printf '%-58s %s\n' "$1" "$2"; }
t() { # t SECS CMD...: runs CMD, prints "exit N in S s"
  local s=$1; shift; local t0=$(date +%s.%N)
  timeout "$s" "$@" >out.log 2>err.log; local rc=$?
  printf 'exit %s in %.2f s' "$rc" "$(echo "$(date +%s.%N) - $t0" | bc)"
}
S=(--runs 1 --shots 50 --seed 1)
P1=${PORT:-47811}; P2=$((P1+1))   # the dead boards' ports (PORT=... to move them)

# 1. Data loss.
mkdir -p sweep/sub && echo mine > sweep/thesis.tex
r=$(t 120 "$BIN" cannon --lambda-sweep "${S[@]}" --out sweep)
say "lambda-sweep into a dir with other files" "$r; thesis.tex $( [ -e sweep/thesis.tex ] && echo kept || echo GONE)"
r=$(t 120 "$BIN" cannon --lambda-sweep "${S[@]}" --out sweep --force)
say "  ... with --force" "$r; thesis.tex $( [ -e sweep/thesis.tex ] && echo kept || echo GONE)"
"$BIN" cannon "${S[@]}" --out study >/dev/null 2>&1
r=$(t 60 "$BIN" plot study --out study/curve.csv)
say "plot --out DIR/curve.csv" "$r; curve.csv is $(file -b study/curve.csv | cut -c1-20)"
r=$(t 60 "$BIN" plot study --out x.txt); say "plot --out x.txt" "$r"
r=$(t 60 "$BIN" darts --robot wam --picture x.jpgx); say "darts --picture x.jpgx" "$r"
mkdir -p sym && echo precious > precious.txt && ln -s "$W/precious.txt" sym/.curve.csv.tmp
r=$(t 60 "$BIN" cannon "${S[@]}" --out sym)
say "planted symlink sym/.curve.csv.tmp" "$r; precious.txt $(head -c 8 precious.txt | tr -c '[:print:]' '?'); curve.csv $( [ -L sym/curve.csv ] && echo SYMLINK || echo file)"

# 2. Two writers.
both=0; mixed=0
for i in 1 2 3 4 5 6; do
  rm -rf two; "$BIN" cannon --runs 1 --shots 400 --seed 1 --out two >/dev/null 2>&1 & a=$!
  "$BIN" cannon --runs 1 --shots 400 --seed 2 --out two >/dev/null 2>&1 & b=$!
  wait $a; ra=$?; wait $b; rb=$?
  [ $ra = 0 ] && [ $rb = 0 ] && both=$((both+1))
done
say "two studies into one --out (6 pairs)" "both exit 0 in $both"
for i in 1 2 3 4 5 6; do
  mkdir -p twof; "$BIN" cannon --runs 1 --shots 400 --seed 1 --out twof --force >/dev/null 2>&1 & a=$!
  "$BIN" cannon --runs 1 --shots 400 --seed 2 --out twof --force >/dev/null 2>&1 & b=$!
  wait $a; wait $b
  s=$(grep -o '"seed": [0-9]*' twof/summary.json 2>/dev/null | head -1)
  for seed in 1 2; do
    "$BIN" cannon --runs 1 --shots 400 --seed $seed --out ref$seed --force >/dev/null 2>&1
  done
  cmp -s twof/curve.csv ref1/curve.csv && c=1 || { cmp -s twof/curve.csv ref2/curve.csv && c=2 || c=?; }
  case "$s" in *1) j=1;; *2) j=2;; *) j=?;; esac
  [ "$c" != "$j" ] && mixed=$((mixed+1))
done
say "  ... with --force (6 pairs): curve/summary of two seeds" "$mixed"

# 3. Damaged checkpoints.
CK=(cannon --runs 2 --shots 20000 --seed 1 --checkpoint-secs 1)
"$BIN" "${CK[@]}" --out ck0 >/dev/null 2>&1 & p=$!; sleep 4; kill -INT $p; wait $p
"$BIN" "${CK[@]}" --out ckref >/dev/null 2>&1
if [ -e ck0/checkpoint.bin ]; then
  n=$(stat -c %s ck0/checkpoint.bin); ok=0; same=0
  for k in $(seq 1 20); do
    rm -rf ckf; cp -r ck0 ckf
    python3 - "$n" "$k" <<'PY'
import sys; n,k=int(sys.argv[1]),int(sys.argv[2]); p='ckf/checkpoint.bin'
b=bytearray(open(p,'rb').read()); i=n-1-(k*37)%min(n,4000); b[i]^=1<<(k%8); open(p,'wb').write(b)
PY
    "$BIN" "${CK[@]}" --resume ckf >/dev/null 2>&1 && { ok=$((ok+1)); cmp -s ckf/curve.csv ckref/curve.csv || same=$((same+1)); }
  done
  say "20 bit flips near the end of checkpoint.bin ($n B)" "$ok resumed with exit 0, $same of them with other results"
  rm -rf ckf; cp -r ck0 ckf; printf 'x' >> ckf/checkpoint.bin
  r=$(t 120 "$BIN" "${CK[@]}" --resume ckf); say "a trailing byte" "$r"
  rm -rf ckf; cp -r ck0 ckf; rm ckf/checkpoint.bin; mkfifo ckf/checkpoint.bin
  r=$(t 10 "$BIN" "${CK[@]}" --resume ckf); say "a FIFO as the checkpoint" "$r"
  rm -rf ckf; cp -r ck0 ckf; rm ckf/checkpoint.bin; ln -s /dev/zero ckf/checkpoint.bin
  r=$( (ulimit -v 4000000; t 20 "$BIN" "${CK[@]}" --resume ckf) ); say "/dev/zero as the checkpoint (4 GB cap)" "$r"
else say "checkpoint" "none written"; fi
r=$(t 120 "$BIN" cannon --runs 1 --shots 20000 --seed 1 --checkpoint-secs 1e-9 --out tiny)
say "--checkpoint-secs 1e-9, 20000 shots" "$r"
r=$(t 120 "$BIN" cannon --runs 1 --shots 20000 --seed 1 --out tinyref)
say "  ... default interval" "$r"

# 4. Unbounded counts (5 s each).
M=18446744073709551615; M32=4294967295
r=$(t 5 "$BIN" cannon --algo gpr-final --teacher-shots $M "${S[@]}" --out ts); say "--teacher-shots 2^64-1" "$r"
r=$(t 5 "$BIN" bench crkr --episodes $M); say "bench crkr --episodes 2^64-1" "$r"
r=$(t 5 "$BIN" bench dmp --steps $M); say "bench dmp --steps 2^64-1" "$r"
r=$(t 5 "$BIN" demo --shots $M); say "demo --shots 2^64-1" "$r"
r=$(t 5 "$BIN" link check --via loopback --count $M32); say "link check --count 2^32-1" "$r"
r=$(t 5 "$BIN" bench link --episodes $M32); say "bench link --episodes 2^32-1" "$r"
r=$(t 5 "$BIN" qemu --boot-timeout-s 0); say "qemu --boot-timeout-s 0" "$r; $(head -c 80 err.log | tr '\n' ' ')"

# 5. Slow failure: a silent board and a garbage board (python listeners on loopback).
python3 - "$P1" "$P2" <<'PY' & L=$!
import socket, threading, time, os
def serve(port, garbage):
    s = socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", port)); s.listen(16)
    while True:
        c, _ = s.accept()
        def h(c=c):
            t0 = time.time()
            try:
                while time.time() - t0 < 120:
                    if garbage: c.send(os.urandom(64) + b"\x00"); time.sleep(0.001)
                    else: time.sleep(0.1)
            except OSError: pass
            c.close()
        threading.Thread(target=h, daemon=True).start()
import sys
for p, g in ((int(sys.argv[1]), False), (int(sys.argv[2]), True)):
    threading.Thread(target=serve, args=(p, g), daemon=True).start()
time.sleep(300)
PY
sleep 1
r=$(t 120 "$BIN" link check --via tcp:127.0.0.1:$P1 --count 1); say "link check, silent board" "$r"
r=$(t 120 "$BIN" link check --via tcp:127.0.0.1:$P1 --count 1 --timeout-ms 1); say "link check, silent board, --timeout-ms 1" "$r"
r=$(t 120 "$BIN" link check --via tcp:127.0.0.1:$P2 --count 1); say "link check, garbage board" "$r"
r=$(t 120 "$BIN" cannon --via tcp:127.0.0.1:$P1 "${S[@]}" --capacity 100 --out dead)
say "cannon --via a silent board" "$r; checkpoint $( [ -e dead/checkpoint.bin ] && echo LEFT || echo none)"
r=$(t 120 "$BIN" cannon --via tcp:127.0.0.1:$P1 "${S[@]}" --capacity 100 --out dead); say "  ... the plain rerun" "$r; $(head -c 60 err.log)"
kill $L 2>/dev/null; wait $L 2>/dev/null
