# A light far along +x of the first cell: the same legs lean that way instead.
signals:
  - {name: light, at: [40, 0, 0]}
