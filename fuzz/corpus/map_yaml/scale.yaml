image: "m #1.png"
mode: scale
resolution: "0.1"
origin: [0, 0, 0]
negate: 1
occupied_thresh: 0.7
free_thresh: 0.2
