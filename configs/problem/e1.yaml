# Scenario E1: scenario 1 with every x, y and R multiplied by 0.38, on matplotlib's
# embedded Jacksboro DEM (344 x 403 cells; no download needed). z is kept as is.
# x, y in grid cells (x = column, y = row, 1-based); z in metres above ground.
kind: terrain
name: e1
dem: jacksboro
start: [76, 38, 150]
end: [304, 304, 150]
threats:                       # [cx, cy, R]: infinitely tall vertical cylinders
  - [152, 190, 30.4]
  - [228, 76, 26.6]
  - [190, 133, 30.4]
  - [133, 76, 26.6]
  - [266, 209, 26.6]
  - [247, 285, 30.4]
z_bounds: [100, 200]           # [zmin, zmax] above ground
cost: spso                     # spso (reference code, Table 2) | paper (eqs. 22-28)
azimuth: reference             # spherical decoder: the reference's phi quirk (harmless here: heading ~45 deg)
encoding: cartesian            # cartesian | spherical (SPSO's algorithm config sets it)
data_dir: ${oc.select:data_dir,null}  # the top-level data_dir; null outside Hydra
