# Scenario E4: scenario 4 with every x, y and R multiplied by 0.38, on matplotlib's
# embedded Jacksboro DEM (344 x 403 cells; no download needed). z is kept as is.
# x, y in grid cells (x = column, y = row, 1-based); z in metres above ground.
kind: terrain
name: e4
dem: jacksboro
start: [38, 323, 150]
end: [323, 38, 150]
threats:                       # [cx, cy, R]: infinitely tall vertical cylinders
  - [95, 266, 26.6]
  - [152, 209, 30.4]
  - [209, 152, 26.6]
  - [266, 95, 26.6]
  - [114, 133, 22.8]
  - [228, 266, 22.8]
  - [304, 190, 19]
z_bounds: [100, 200]           # [zmin, zmax] above ground
cost: spso                     # spso (reference code, Table 2) | paper (eqs. 22-28)
azimuth: heading               # spherical decoder: phi from the x-axis; the reference's quirk would point
                               # the azimuth window away from the goal (heading -41 deg): every run infeasible
encoding: cartesian            # cartesian | spherical (SPSO's algorithm config sets it)
data_dir: ${oc.select:data_dir,null}  # the top-level data_dir; null outside Hydra
