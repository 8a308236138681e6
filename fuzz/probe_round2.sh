#!/bin/bash
# The repeat of issue 17's adversarial pass (docs/hardening.md, "Repeat"): variants of each item of the issue that
# the tests do not spell out. One line per case: exit code, a flag, the first line of stderr. Flags: CRASH/HANG
# (exit >= 124: a signal or the 60 s timeout), INTERNAL (an "internal error" message), MULTILINE (an error of more
# than one line). Exits 1 when any case is flagged or the scene's files changed.
#   fuzz/probe_round2.sh build/reference/rsmref
set -u
B=$(cd "$(dirname "${1:?usage: probe_round2.sh RSMREF}")" && pwd)/$(basename "$1")
D=$(cd "$(dirname "$0")/../data" && pwd); W=$(mktemp -d); trap 'rm -rf "$W"' EXIT; cd "$W"; flagged=0; cases=0
cp -r $D/cornell-box scene; cp -r $D/cornell-box scene2
run() { local name=$1; shift; timeout 60 "$@" >out.txt 2>err.txt; rc=$?; lines=$(wc -l <err.txt); first=$(head -c 160 err.txt | head -1)
  flag=""; [ $rc -ge 124 ] && flag="CRASH/HANG"; grep -q "internal error" err.txt && flag="$flag INTERNAL"; [ $rc -ne 0 ] && [ "$lines" -gt 1 ] && flag="$flag MULTILINE"
  cases=$((cases + 1)); [ -n "$flag" ] && flagged=$((flagged + 1))
  printf '%-34s rc=%-3s %-18s %s\n' "$name" "$rc" "$flag" "$first"; }
S="--rsm-size 16 --resolution 16x16"
run eps-1e30           $B reference scene $S --ray-epsilon 1e30 -o r.exr
run eps-neg            $B reference scene $S --ray-epsilon -1 -o r.exr
run eps-denorm         $B reference scene $S --ray-epsilon 1e-45 -o r.exr
run bias-1e38          $B estimate scene $S --shadow-bias 3e38 -o e.exr
run ppd-nan            $B compare r.exr r.exr --ppd nan -o c
run ppd-1e-300         $B compare r.exr r.exr --ppd 1e-300 -o c
run tile-neg           $B reference scene $S --tile -1/4 -o t.exr
run tile-huge          $B reference scene $S --tile 3/99999999999999999999 -o t.exr
run tile-0of0          $B reference scene $S --tile 0/0 -o t.exr
run tile-hex           $B reference scene $S --tile 0x1/4 -o t.exr
$B reference scene $S -o r.exr >/dev/null 2>&1; $B estimate scene $S -o e.exr >/dev/null 2>&1
run compare-ok         $B compare e.exr r.exr -o c1
run blur-exp-1e39      $B estimate scene $S --blur-normal-exponent 1e39 -o e2.exr
run blur-size-even     $B estimate scene $S --blur-size 16 -o e2.exr
run blur-size-huge     $B estimate scene $S --blur-size 100001 -o e2.exr
run indirect-scale-tiny $B estimate scene $S --indirect-scale 1e-30 -o e2.exr
run paths-huge         $B estimate scene $S --paths 2147483647 -o e2.exr
run slots-0            $B estimate scene $S --slots 0 -o e2.exr
run rsm-size-huge      $B reference scene --rsm-size 1000000 --resolution 16x16 -o r2.exr
run res-0x0            $B reference scene --rsm-size 16 --resolution 0x0 -o r2.exr
run res-neg            $B reference scene --rsm-size 16 --resolution -16x16 -o r2.exr
run res-overflow       $B reference scene --rsm-size 16 --resolution 4294967312x16 -o r2.exr
run eye-eq-target      $B reference scene $S --eye 0,1,0 --target 0,1,0 -o r2.exr
run eye-nan            $B reference scene $S --eye nan,1,0 -o r2.exr
run light-dir-zero     $B reference scene $S --light-direction 0,0,0 -o r2.exr
run light-int-neg      $B reference scene $S --light-intensity -5 -o r2.exr
run light-int-huge     $B reference scene $S --light-intensity 1e39 -o r2.exr
run yfov-0             $B reference scene $S --yfov 0 -o r2.exr
run out-is-input       $B reference scene $S -o scene/cornell-box.gltf
run out-is-input2      $B estimate scene $S -o scene/cornell-box.bin
run out-dir-slash      $B reference scene $S -o ./
ln -s /etc/passwd scene2/evil.bin 2>/dev/null; sed -i 's/cornell-box.bin/evil.bin/' scene2/cornell-box.gltf
run symlink-outside    $B info scene2
printf '{"asset":{"version":"2.0"},"buffers":[{"uri":"../../../../etc/passwd","byteLength":10}]}' > trav.gltf
run uri-traversal      $B info trav.gltf
printf '{"asset":{"version":"2.0"},"buffers":[{"uri":"/etc/passwd","byteLength":10}]}' > abs.gltf
run uri-absolute       $B info abs.gltf
head -c 1000 /dev/urandom > junk.exr
run compare-junk       $B compare junk.exr r.exr -o c2
run validate-junk      $B validate --port scene --golden scene
run merge-one          $B merge r.exr -o m.exr
run merge-self         $B merge r.exr r.exr -o r.exr
run setup-dup-keys     bash -c "printf '{\"camera\":{\"yfov\":40,\"yfov\":50}}' > s.json; $B reference scene $S --setup s.json -o r3.exr"
run setup-deep         bash -c "python3 -c \"print('['*100000 + ']'*100000)\" > d.json; $B reference scene $S --setup d.json -o r3.exr"
run thresholds-deep    bash -c "python3 -c \"print('{\\\"a\\\":'*50000 + '1' + '}'*50000)\" > t.json; $B validate --port scene --golden scene --thresholds t.json"
run points-nan         bash -c "printf 'nan,0,0,0,1,0\n' > p.csv; $B reference scene $S --points p.csv -o p.json"
run points-inf-normal  bash -c "printf '0,0.1,0,0,inf,0\n' > p.csv; $B reference scene $S --points p.csv -o p.json"
run points-zero-normal bash -c "printf '0,0.1,0,0,0,0\n' > p.csv; $B reference scene $S --points p.csv -o p.json"
run points-empty       bash -c "printf '' > p.csv; $B reference scene $S --points p.csv -o p.json"
run mem-tiny           $B reference scene $S --max-memory 1 -o r4.exr
run mem-garbage        $B reference scene $S --max-memory 12Q -o r4.exr
run mem-huge           $B reference scene $S --max-memory 99999999999999999999999T -o r4.exr
run threads-huge       $B reference scene $S --threads 100000 -o r4.exr
run golden-out-existing $B golden scene --rsm-size 8 --resolution 8x8 -o scene
run sweep-no-args      $B sweep scene -o sw
changed=0
for f in cornell-box.gltf cornell-box.bin; do cmp -s "scene/$f" "$D/cornell-box/$f" || { echo "CHANGED: scene/$f"; changed=1; }; done
echo "probe_round2: $cases cases, $flagged flagged, inputs $([ $changed = 0 ] && echo unchanged || echo CHANGED)"
[ $flagged = 0 ] && [ $changed = 0 ]
