# A light far below the first cell (development units): legs whose division heading
# reads env:light grow toward it (tools/polyphenism.py).
signals:
  - {name: light, at: [0, 0, -40]}
