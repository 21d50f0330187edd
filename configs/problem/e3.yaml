# Scenario E3: scenario 3 with every x, y and R multiplied by 0.38, on matplotlib's
# embedded Jacksboro DEM (344 x 403 cells; no download needed). z is kept as is.
# x, y in grid cells (x = column, y = row, 1-based); z in metres above ground.
kind: terrain
name: e3
dem: jacksboro
start: [38, 304, 150]
end: [342, 38, 150]
threats:                       # [cx, cy, R]: infinitely tall vertical cylinders
  - [114, 247, 26.6]
  - [171, 190, 30.4]
  - [228, 133, 26.6]
  - [285, 95, 22.8]
  - [133, 152, 22.8]
  - [247, 228, 26.6]
  - [190, 76, 22.8]
z_bounds: [100, 200]           # [zmin, zmax] above ground
cost: spso                     # spso (reference code, Table 2) | paper (eqs. 22-28)
azimuth: heading               # spherical decoder: phi from the x-axis; the reference's quirk would point
                               # the azimuth window away from the goal (heading -41 deg): every run infeasible
encoding: cartesian            # cartesian | spherical (SPSO's algorithm config sets it)
data_dir: ${oc.select:data_dir,null}  # the top-level data_dir; null outside Hydra
