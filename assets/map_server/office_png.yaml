# The office map again, as an RGBA PNG (slightly tinted colours that average to the PGM's grays),
# written in ROS 2 map_server style: quoted image name, explicit mode.
image: "office.png"
mode: trinary
resolution: 0.05
origin: [-2.0, -1.0, 0.0]   # the lower-left pixel's corner, in the map frame
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
