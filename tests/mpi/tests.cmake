# MPI tests of the parallel pieces: hbsph_mpi_test(name source nranks [args...]) from tests/CMakeLists.txt.
hbsph_mpi_test(mpi_output_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_output.c 2)
hbsph_mpi_test(mpi_output_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_output.c 1)
# Neighbour lists and halo against an O(N^2) brute force over all periodic images.
hbsph_mpi_test(mpi_neighbours_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_neighbours.c 1)
hbsph_mpi_test(mpi_neighbours_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_neighbours.c 2)
# Repeated migration: identity, carried data, cell ownership and the halo's (gid, image) set every round.
hbsph_mpi_test(mpi_migration_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_migration.c 1)
hbsph_mpi_test(mpi_migration_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_migration.c 2)
# ... on 4 (oversubscribed) ranks: several neighbour ranks and directory homes per rank.
hbsph_mpi_test(mpi_migration_4 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_migration.c 4)
# The curves against brute force; sfc, slab and graph balance on a non-uniform load, the repartition
# trigger, the distributed map against the gathered one, rank-independent density.
hbsph_mpi_test(mpi_partition_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_partition.c 1)
hbsph_mpi_test(mpi_partition_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_partition.c 2)
hbsph_mpi_test(mpi_partition_4 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_partition.c 4)
# Throughput benchmark (scripts/bench_neighbours.sh), not a ctest test.
add_executable(bench_neighbours ${CMAKE_CURRENT_SOURCE_DIR}/mpi/bench_neighbours.c)
target_link_libraries(bench_neighbours PRIVATE hbsph_core)
# The physics terms against closed forms and pair-by-pair sums; the Picard matrix against the residual.
hbsph_mpi_test(mpi_terms_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 1)
hbsph_mpi_test(mpi_terms_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2)
# ... with the Morris wall velocity and the harmonic mean (the matrix, residual and momentum balance share
# HbsphWallBeta and HbsphViscosityPairMean; the wall term is what the test adds up pair by pair)
hbsph_mpi_test(mpi_terms_morris_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -wall_velocity morris -visc_mean harmonic)
# ... with moving walls (every wall particle sliding along x): the walls' velocities enter the residual and,
# through the Picard iteration's right-hand side, nothing of the matrix; momentum balance and A u - W b - g = F
hbsph_mpi_test(mpi_terms_moving_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -test_moving_walls -wall_velocity morris)
# This core's limits (flop/s, triad bandwidth, gathers, square roots) for scripts/bench_phases.sh; not a test.
add_executable(bench_core ${CMAKE_CURRENT_SOURCE_DIR}/mpi/bench_core.c)
target_link_libraries(bench_core PRIVATE hbsph_core)
# ... with the operator options of issue 14 (docs/OPERATORS.md): the quadratic no-slip flow on the lattice
# (exact gradient and k Lap u), Couette flow on disordered particles (exact gradient and pair shear rates;
# a_v = 0 for the consistent operator), momentum and the Picard matrix against the residual (its
# G-dependent, non-symmetric part included). -wall_beta_max 10: beta = 1 + d_j/d_i uncapped (exactness).
hbsph_mpi_test(mpi_terms_accurate_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -rheology newtonian -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_consistent_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -visc_operator consistent -rheology newtonian -wall_beta_max 10)
# ... at rho0 = 1000 (water, the free-surface scenes): the Laplacian's normalisation is that of the kernel's
# moments, not of the acceleration's 1/rho (before the fix a_v came out rho0 times k Lap u / rho0)
hbsph_mpi_test(mpi_terms_accurate_rho1000_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -rheology newtonian -wall_beta_max 10 -rho0 1000)
hbsph_mpi_test(mpi_terms_consistent_rho1000_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -visc_operator consistent -rheology newtonian -wall_beta_max 10 -rho0 1000)
hbsph_mpi_test(mpi_terms_accurate_hb_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 1 -operators accurate -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_pair_morris_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -wall_velocity morris -visc_operator consistent -wall_beta_max 10)
# The exact Jacobian of the operator options (test 7, -visc_jacobian exact, the newton preset's default with
# the pair shear rate) against central differences of the residual, every wall particle with a velocity of
# its own (it enters du and the walls' pair gradients, not the direction): Herschel-Bulkley with the
# normalised operator and quadratic walls on 1 rank and the consistent one with Morris walls on 2 (the two
# tests above), and on 2 ranks the normalised operator with Morris walls and with walls at rest (f = 1), the
# consistent operator with quadratic walls (its mu_i G_i s1_i term), and the SPH gradient with Morris walls
# (R = I).
hbsph_mpi_test(mpi_terms_exact_morris_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -wall_velocity morris -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_exact_zero_walls_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -wall_velocity zero)
hbsph_mpi_test(mpi_terms_exact_consistent_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -visc_operator consistent -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_exact_sph_gradient_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -shear_gradient sph -visc_operator morris -wall_velocity morris -wall_beta_max 10)
# ... and in 3D (the scene's default set, 7 rows, a short periodic box)
# ... with the viscosity of the gradient norm (-shear_rate_norm gradient, inputs/cavity-bingham.opts): its
# d gd/d G (G/gd) in the exact Jacobian's products of the normalised and consistent operators and of the
# paper's (ExactLoop), the pair shear rates of Couette flow against S sqrt(1 + 0.4^2)
hbsph_mpi_test(mpi_terms_exact_gradient_norm_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -shear_rate_norm gradient -wall_velocity morris -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_exact_consistent_gradient_norm_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -visc_operator consistent -shear_rate_norm gradient -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_paper_gradient_norm_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -shear_rate_norm gradient)
hbsph_mpi_test(mpi_terms_exact_3d_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -operators accurate -dim 3 -lx 0.3 -ny 7 -wall_beta_max 10)
# ... with the upper wall free slip (-upper_wall_slip; issue 12's slump floor): the uniform flow of test 9,
# and momentum, the Picard matrix against the residual, the exact Jacobian against central differences and
# the explicit half loop with the slip wall's rows, for the paper's operators (SPH gradient, Morris form,
# walls at rest; its exact Jacobian), the accurate set (quadratic no-slip walls, normalised operator,
# Herschel-Bulkley) and the consistent operator with Morris walls (its s1_i and A_i without the slip wall)
hbsph_mpi_test(mpi_terms_slip_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -upper_wall_slip)
hbsph_mpi_test(mpi_terms_slip_accurate_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -upper_wall_slip -operators accurate -wall_beta_max 10)
hbsph_mpi_test(mpi_terms_slip_consistent_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -upper_wall_slip -operators accurate -visc_operator consistent -wall_velocity morris -wall_beta_max 10)
# Free-surface detection (issue 12) on a dam-break column (2D and 3D) and a slump block: exactly the outer
# layer of the lattice flagged, and every class, lambda and normal equal to an O(N^2) brute force of the
# same criterion, on the lattice and on disordered particles.
hbsph_mpi_test(mpi_free_surface_dambreak_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_free_surface.c 2 -scene dambreak -dambreak_n 8 -dambreak_length 0.3 -rheology newtonian)
hbsph_mpi_test(mpi_free_surface_dambreak3d_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_free_surface.c 2 -scene dambreak -dim 3 -dambreak_n 6 -dambreak_length 0.2 -rheology newtonian)
hbsph_mpi_test(mpi_free_surface_slump_1 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_free_surface.c 1 -scene slump -slump_n 8 -slump_tau_prime 0.2 -rheology bingham)
# ... with the wall particles taking the viscosity of the interacting fluid particle (no Shepard chain in the
# exact Jacobian)
hbsph_mpi_test(mpi_terms_pairwall_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -wall_viscosity pair)
# ... and in a periodic box shorter than twice the reach, where a row lists a neighbour through two images
# (the Picard matrix merges them; the Jacobian's product then takes A x from the matrix)
hbsph_mpi_test(mpi_terms_shortbox_2 ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_terms.c 2 -lx 0.3)
