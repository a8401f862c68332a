#!/usr/bin/env python3
"""Markdown table of run_sweep.py results (python3 only).

Usage: make_table.py SWEEP.jsonl...   (a model in several files: the last row wins; rows in the
order first seen)
"""
import json, sys

if len(sys.argv) < 2 or sys.argv[1] in ('-h', '--help'):
    print(__doc__.strip())
    sys.exit(0 if len(sys.argv) >= 2 else 2)
rows = {}
for fn in sys.argv[1:]:
    with open(fn) as f:
        for line in f:
            if line.strip():
                r = json.loads(line)
                rows[r['model']] = r
print('| model | faces in | faces after clean-up | base faces | build s (tool / wall) | peak B/face '
      '| stream bytes | Draco cl 7 bytes | ratio | decode ok |')
print('|---|---:|---:|---:|---:|---:|---:|---:|---:|---|')
for k, r in rows.items():
    if r.get('build_rc') != 0:
        print('| %s | - | - | - | - | - | - | - | - | build error: %s |'
              % (k, str(r.get('build_err', r.get('build_rc')))[:80].replace('|', '/').replace('\n', ' ')))
        continue
    drc = r.get('draco_bytes')
    # * : Draco cannot read the input's format; it encoded pmstream's decoded full mesh instead.
    drc_cell = '-' if drc is None else '%d%s' % (drc, '*' if r.get('draco_from_decoded') else '')
    ok = r.get('checksum_ok') and r.get('lod_rc') == 0 and r.get('info_rc') == 0
    print('| %s | %d | %d | %d | %.2f / %.2f | %d | %d | %s | %s | %s |' % (
        k, r['input_faces'], r['cleaned_faces'], r['base_faces'], r['seconds'], r['build_wall'],
        r['B_per_face'], r['bytes'], drc_cell, '%.2f' % r['ratio'] if drc else '-', 'yes' if ok else 'NO'))
