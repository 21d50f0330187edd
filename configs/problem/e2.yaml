# Scenario E2: scenario 2 with every x, y and R multiplied by 0.38, on matplotlib's
# embedded Jacksboro DEM (344 x 403 cells; no download needed). z is kept as is.
# x, y in grid cells (x = column, y = row, 1-based); z in metres above ground.
kind: terrain
name: e2
dem: jacksboro
start: [19, 19, 150]
end: [304, 304, 170]
threats:                       # [cx, cy, R]: infinitely tall vertical cylinders
  - [76, 87.4, 26.6]
  - [228, 95, 26.6]
  - [171, 209, 26.6]
  - [266, 228, 19]
  - [76, 190, 22.8]
  - [190, 304, 22.8]
z_bounds: [100, 200]           # [zmin, zmax] above ground
cost: spso                     # spso (reference code, Table 2) | paper (eqs. 22-28)
azimuth: reference             # spherical decoder: the reference's phi quirk (harmless here: heading ~45 deg)
encoding: cartesian            # cartesian | spherical (SPSO's algorithm config sets it)
data_dir: ${oc.select:data_dir,null}  # the top-level data_dir; null outside Hydra
