#!/bin/bash
# A/B at equal costs, run from the repository root: OLD (a bin folder of the build before 9b5b762, one
# request per tile; here /tmp/tcp-bin, built from ba5139b) against NEW (build/bin, 9b5b762), the
# paper schedule at the bench's tiles and the ready schedule at readyScheduleTiles', 2 views, the
# costs of simulate-cheap-first's calibration. Prints "BUILD SCENE p NETWORK SCHEDULE predicted-ms".
OLD=${OLD:-/tmp/tcp-bin}
NEW=${NEW:-build/bin}
run() { # bin scene r c blocks tilesPaper net cost
  for sch in paper ready; do
    if [ $sch = paper ]; then t="--tiles $6"; else t=""; fi
    $1/ertvr simulate $2 --renderers $3 --compositors $4 --blocks $5 $t --network $7 --cost $8 --views 2 --schedule $sch --no-reference --stats /tmp/ab.json --out /tmp/ab.exr >/dev/null 2>&1
    python3 -c "
import json,statistics as st;f=json.load(open('/tmp/ab.json'))['frames'];print('$1 $(basename $2) p=$(($3+$4)) $7 $sch %.3f'%st.mean(x['wall_ms'] for x in f))"
  done
}
CT=25.66,1.08,3.53,1788; BH=25.4,93.3,3.88,2121
for b in "$OLD" "$NEW"; do
  for net in 10,2 2,12.5; do
    run $b deploy/scenes/ct-head.json 27 5 7x7x7 22x22 $net $CT
    run $b deploy/scenes/ct-head.json 55 9 8x8x8 18x18 $net $CT
    run $b deploy/scenes/ct-head.json 109 19 8x8x8 14x14 $net $CT
    run $b deploy/scenes/big-head.json 436 76 16x16x16 20x20 $net $BH
    run $b deploy/scenes/big-head.json 872 152 20x20x20 20x20 $net $BH
  done
done
