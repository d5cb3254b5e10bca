# Whole runs of hbsph checked against the exact profile, a 1-rank run, or the expected refusal.
# Tolerances: the lattice reference of PHYSICS.md ("What a correct implementation reaches") is what these
# operators give at steady state on this layout; each bound is that reference plus a stated margin.
find_program(PYTHON3 python3 REQUIRED)
# Debian's python3 (numpy, matplotlib from scripts/setup.sh), for the scripts that need numpy.
find_program(SYSTEM_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
string(REPLACE ";" " " HBSPH_MPIFLAGS "${MPIEXEC_PREFLAGS}")
set(HBSPH_RUN ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/run_case.py --hbsph $<TARGET_FILE:hbsph> --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}")
set(HBSPH_RUN_OUT ${CMAKE_CURRENT_BINARY_DIR}/run-out)
# orte_execute_quiet: no mpiexec banner when a rank exits non-zero (a refusal is one line, see errors.h)
set(HBSPH_RUN_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl=self,vader,tcp;OMPI_MCA_btl_vader_single_copy_mechanism=none;OMPI_MCA_orte_execute_quiet=1")

# hbsph_run_test(name ranks CHECKS ... ARGS ...)
function(hbsph_run_test name ranks)
  cmake_parse_arguments(T "" "" "CHECKS;ARGS;FIXTURES_SETUP;FIXTURES_REQUIRED" ${ARGN})
  add_test(NAME ${name} COMMAND ${HBSPH_RUN} --ranks ${ranks} --out ${HBSPH_RUN_OUT}/${name} ${T_CHECKS} -- ${T_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS run TIMEOUT 900 PROCESSORS ${ranks} ENVIRONMENT "${HBSPH_RUN_ENV}")
  if(T_FIXTURES_SETUP)
    set_tests_properties(${name} PROPERTIES FIXTURES_SETUP "${T_FIXTURES_SETUP}")
  endif()
  if(T_FIXTURES_REQUIRED)
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED "${T_FIXTURES_REQUIRED}")
  endif()
endfunction()

# The benchmark with the paper's operators, which the tests below pin (their references were measured with
# them; a later -operators accurate overrides it); the scene's defaults (the accurate set) are tested by
# run_default_* below.
set(BENCH -options_file ${CMAKE_SOURCE_DIR}/inputs/poiseuille.opts -progress_interval 0 -operators paper)
set(BENCH_DEFAULT -options_file ${CMAKE_SOURCE_DIR}/inputs/poiseuille.opts -progress_interval 0)
# The Bingham cavity with the paper's operators and the bi-viscosity model, the inputs' set before
# 2026-12-22 (now accurate + Bercovier-Engelman): the tests of the Picard fall-back, its restart and the
# unyielded fraction were measured with it and keep it.
set(CAVB_PAPER -options_file ${CMAKE_SOURCE_DIR}/inputs/cavity-bingham.opts -operators paper -rheology bingham -hb_gamma0 1e-3 -shear_rate_norm strain)

# Newtonian channel, explicit viscosity, 2 ranks: lattice reference 0.027 at 21 rows (measured 0.0197).
hbsph_run_test(run_newtonian_explicit_ny21 2 CHECKS --max err_l2_rel=0.03 --max err_linf_rel=0.03
  ARGS ${BENCH} -ny 21 -rheology newtonian -viscous_scheme explicit -t_final 1.5)

# The HB benchmark at 11 rows to steady state, implicit, under each converging preset, against the exact
# profile (PHYSICS.md's lattice reference 0.43; scripts/lattice_reference.py gives 0.4273 for these
# operators with Shepard wall viscosity; measured 0.4270: bound 0.45) and against that lattice model row by
# row (measured 5.2e-4 of max u, from weak compressibility and the steady tolerance: bound 2e-3).
add_test(NAME lattice_reference_ny11 COMMAND ${SYSTEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/lattice_reference.py --ny 11 --treatment C
  --mean arithmetic --fluid HB --no-profiles --csv ${HBSPH_RUN_OUT}/lattice_ny11_C.csv)
set_tests_properties(lattice_reference_ny11 PROPERTIES LABELS run FIXTURES_SETUP lattice11)
foreach(s newton jfnk picard)
  hbsph_run_test(run_hb_${s}_ny11 2 CHECKS --max err_l2_rel=0.45 --equal steady=true --equal status=\"ok\"
    --lattice ${HBSPH_RUN_OUT}/lattice_ny11_C.csv 2e-3
    ARGS ${BENCH} -ny 11 -visc_solver ${s} FIXTURES_REQUIRED lattice11)
endforeach()
# The smooth regularisation of Bercovier & Engelman in the solver (its formula and derivative are
# unit_test_rheology's), under the checks of the bi-viscosity cap above (the
# exact profile, and the lattice model of the capped Herschel-Bulkley fluid within 2e-3 of max u): the two
# viscosities differ by at most (gd0/gd)^2/2 relative where gd >> gd0 (2e-8 at the wall shear rate, ~5 1/s)
# and otherwise only in the plug, whose speed the yielded fluid sets. Measured: ux differs from
# run_hb_newton_ny11's by 7.2e-9 (u_max 0.45), err_l2_rel 0.426984 against 0.426991, steady at the same step.
hbsph_run_test(run_bercovier_engelman_ny11 2 CHECKS --max err_l2_rel=0.45 --equal steady=true --equal status=\"ok\"
  --lattice ${HBSPH_RUN_OUT}/lattice_ny11_C.csv 2e-3
  ARGS ${BENCH} -ny 11 -visc_solver newton -rheology bercovier_engelman FIXTURES_REQUIRED lattice11)

# Near the Bingham limit, gd0 = 1e-8 (plug viscosity tau0/gd0 = 5e7 against ~0.1 at the walls), 11 rows, 2
# ranks: Picard and Newton run to steady state without a failed step. Both failed before (Picard: CG stopped
# by GAMG's Chebyshev smoother, an indefinite preconditioner under that contrast; Newton: the same
# preconditioner under GMRES gave poor directions and line-search failures); the first failed solve now
# switches the AMG to SOR smoothing and repeats. Picard still meets that failure (smoother_switches = 1:
# the path is exercised); Newton with the exact Jacobian met it on the branch of issue 13 but not after its
# merge with the lists and operators of issues 14-16 (measured 0 switches; the cause not isolated), so it
# may take 0 or 1. The lattice model of these
# operators gives 0.4360 at gd0 = 1e-8 (its Picard iteration stalls at a residual of 6e-8: its profile is
# good to ~1e-4 of max u); measured 0.4356: bound 0.445; row by row within 2e-3 of max u as the runs above.
add_test(NAME lattice_reference_g1e8_ny11 COMMAND ${SYSTEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/lattice_reference.py --ny 11 --treatment C
  --mean arithmetic --fluid HB --hb-gamma0 1e-8 --no-profiles --csv ${HBSPH_RUN_OUT}/lattice_ny11_C_g1e8.csv)
set_tests_properties(lattice_reference_g1e8_ny11 PROPERTIES LABELS run FIXTURES_SETUP lattice11g8)
foreach(s newton picard)
  if(s STREQUAL "picard")
    set(switches --equal smoother_switches=1)
  else()
    set(switches --max smoother_switches=1)
  endif()
  hbsph_run_test(run_hb_${s}_g1e8_ny11 2 CHECKS --max err_l2_rel=0.445 --equal steady=true --equal status=\"ok\"
    ${switches} --lattice ${HBSPH_RUN_OUT}/lattice_ny11_C_g1e8.csv 2e-3
    ARGS ${BENCH} -ny 11 -visc_solver ${s} -hb_gamma0 1e-8 FIXTURES_REQUIRED lattice11g8)
endforeach()

# The same with the Morris wall velocity and the harmonic mean (the most accurate operators measured):
# the lattice model of these operators gives 0.2191; measured 0.2187: bound 0.23; row by row as above.
add_test(NAME lattice_reference_morris_ny11 COMMAND ${SYSTEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/lattice_reference.py --ny 11
  --treatment C --mean harmonic --fluid HB --wall-velocity morris --no-profiles --csv ${HBSPH_RUN_OUT}/lattice_ny11_C_morris_harmonic.csv)
set_tests_properties(lattice_reference_morris_ny11 PROPERTIES LABELS run FIXTURES_SETUP lattice11m)
hbsph_run_test(run_hb_morris_harmonic_ny11 2 CHECKS --max err_l2_rel=0.23 --equal steady=true --equal status=\"ok\"
  --lattice ${HBSPH_RUN_OUT}/lattice_ny11_C_morris_harmonic.csv 2e-3
  ARGS ${BENCH} -ny 11 -wall_velocity morris -visc_mean harmonic FIXTURES_REQUIRED lattice11m)
# Newtonian channel with the Morris wall velocity, implicit, 2 ranks: lattice model 0.0047 at 21 rows
# (zero-velocity walls: 0.027); measured 0.0054 (1 rank): bound 0.007.
hbsph_run_test(run_newtonian_morris_ny21 2 CHECKS --max err_l2_rel=0.007 --equal steady=true
  ARGS ${BENCH} -ny 21 -rheology newtonian -wall_velocity morris)
hbsph_run_test(bad_wall_beta_max 2 CHECKS "--fail=-wall_beta_max 0\\.5: allowed >= 1" ARGS ${BENCH} -wall_velocity morris -wall_beta_max 0.5)

# The operator options of issue 14 (docs/OPERATORS.md). The C operators at the steady state of the particle
# model of the same operators (scripts/lattice_reference.py, independent): the residual a_v + b must vanish
# on the lattice (1e-8 of the body force; measured 8e-11), for HB (pair shear rates, quadratic walls) at 11
# and 21 rows, for the consistent operator and the Morris walls with pair shear rates at 11 rows, and for the
# deconvolved gradient at 21 rows.
foreach(c "accurate_ny11:--ny 11 --operators accurate:-ny 11 -operators accurate"
          "accurate_ny21:--ny 21 --operators accurate:-ny 21 -operators accurate"
          "consistent_ny11:--ny 11 --operators accurate --operator consistent:-ny 11 -operators accurate -visc_operator consistent"
          "pairmorris_ny11:--ny 11 --operators accurate --wall-velocity morris:-ny 11 -operators accurate -wall_velocity morris"
          "deconvolved_ny21:--ny 21 --operators accurate --gradient deconvolved:-ny 21 -operators accurate -shear_gradient deconvolved")
  string(REPLACE ":" ";" parts "${c}")
  list(GET parts 0 tag)
  list(GET parts 1 model)
  list(GET parts 2 opts)
  separate_arguments(model)
  separate_arguments(opts)
  add_test(NAME lattice_reference_${tag} COMMAND ${SYSTEM_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/lattice_reference.py ${model}
    --fluid HB --csv ${HBSPH_RUN_OUT}/lattice_${tag}.csv)
  set_tests_properties(lattice_reference_${tag} PROPERTIES LABELS run FIXTURES_SETUP lattice_${tag})
  hbsph_mpi_test(mpi_lattice_steady_${tag} ${CMAKE_SOURCE_DIR}/tests/mpi/test_terms.c 2 ${opts} -wall_beta_max 10
    -lattice_csv ${HBSPH_RUN_OUT}/lattice_${tag}.csv)
  set_tests_properties(mpi_lattice_steady_${tag} PROPERTIES FIXTURES_REQUIRED lattice_${tag})
endforeach()
# The whole run with the accurate operators at 11 rows (to t = 3, where the error has settled: 0.0196-0.0210
# from t = 2.3 to 10; with the background pressure they bring since issue 14's defaults 0.0210 at t = 3.2
# and 0.0198-0.0217 to t = 40): against the exact profile (the model gives 0.0190; measured 0.0211: bound 0.025) and
# the model row by row (measured 3.5e-3 of u_max, from the particles' motion and weak compressibility, which
# the sharp plug feels more than the paper's operators (5.2e-4); 8e-4 at 21 rows: bound 5e-3).
hbsph_run_test(run_hb_accurate_ny11 2 CHECKS --max err_l2_rel=0.025 --equal status=\"ok\" --equal operators=\"accurate\"
  --lattice ${HBSPH_RUN_OUT}/lattice_accurate_ny11.csv 5e-3
  ARGS ${BENCH} -ny 11 -operators accurate -t_final 3 -steady_tol 0 FIXTURES_REQUIRED lattice_accurate_ny11)
# Newtonian channel with the accurate operators: exact on the lattice (the model: 1e-14); the run's floor
# from weak compressibility and the particles' motion: measured 5.9e-4 at 21 rows, 4.1e-4 with the
# background pressure they bring since issue 14 (paper's operators 0.027, Morris walls 0.0054): bound 1e-3.
hbsph_run_test(run_newtonian_accurate_ny21 2 CHECKS --max err_l2_rel=1e-3 --equal steady=true
  ARGS ${BENCH} -ny 21 -rheology newtonian -operators accurate)
# The scene's defaults (no -operators): the accurate set with its background pressure, 2.5 times the wall
# stress G H/2 = 6.25 Pa. At 21 rows to steady state against the exact profile (the model of the operators
# 0.0080; measured 0.0075 on 1 rank: bound 0.0095, the model plus the 11-row run's distance from it) and the
# model row by row (as run_hb_accurate_ny11 at 21 rows: 8e-4 measured before the background pressure:
# bound 2e-3). The newton preset's Jacobian is the exact one (no residual per Krylov iteration): 3.0
# residuals per step measured on 1 rank (2.0 Newton iterations), 19.6 with the matrix-free step it
# replaced. Since -visc_rtol_change (the newton preset's default: -snes_rtol also relative to the step's
# change) and GMRES back to 1e-3: 2.16 residuals per step on 1 rank (1.16 Newton iterations), 3.0 without
# the change test: bound 2.5.
hbsph_run_test(run_default_ny21 2 CHECKS --max err_l2_rel=0.0095 --equal steady=true --equal status=\"ok\" --equal operators=\"accurate\"
  --equal visc_jacobian=\"exact\" --max residuals_per_step=2.5 --equal visc_rtol_change=true
  --min p_background=6.24 --max p_background=6.26 --lattice ${HBSPH_RUN_OUT}/lattice_accurate_ny21.csv 2e-3
  ARGS ${BENCH_DEFAULT} -ny 21 FIXTURES_REQUIRED lattice_accurate_ny21)
# -visc_rtol_change: the same steps as SNES's own test (-visc_rtol_change 0, which waits for -snes_rtol of
# the predictor's own residual) to the nonlinear tolerance, 1e-5 of each column's max, with fewer Newton
# iterations. GMRES to 1e-4 here (the default 1e-3), so that the linear solves' error does not hide the
# nonlinear test's: measured after 400 steps 1.1e-8 for ux, 4.9e-7 for mu_eff in the plug, and 1.40
# against 2.02 Newton iterations per step on 2 ranks (bounds 1.7 and 1.9). With 1e-3 these first 400
# steps, where the flow accelerates and the predictor is less close, take 1.96 against 2.02 (and differ
# by 4.9e-6): the change test pays once the flow has developed (docs/RESULTS.md).
hbsph_run_test(run_rtol_change_off_ny21 2 CHECKS --min snes_per_step=1.9 --equal visc_rtol_change=false
  ARGS ${BENCH_DEFAULT} -ny 21 -max_steps 400 -ksp_rtol 1e-4 -visc_rtol_change 0 FIXTURES_SETUP rtol_change_off)
hbsph_run_test(run_rtol_change_ny21 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/run_rtol_change_off_ny21 1e-5 --max snes_per_step=1.7
  --equal visc_rtol_change=true --equal visc_pair_record=true --min assemblies_from_record=1
  ARGS ${BENCH_DEFAULT} -ny 21 -max_steps 400 -ksp_rtol 1e-4 FIXTURES_REQUIRED rtol_change_off FIXTURES_SETUP pair_record)
# -visc_pair_record (the default): the exact Jacobian assembled at the last residual's point from that
# residual's pair terms is the one evaluated anew, bitwise: the same profile byte for byte and the same
# iteration counts with the record off. The run above assembled from the record (assemblies_from_record on
# rank 0: every assembly of these 400 steps was at the last residual's point, 1.4 per step); this one never.
# (Both paths evaluate the same inline pair term, in viscous.c and in viscous_jacobian.c; a build whose
# compiler fuses multiply-adds differently in the two files, -march with FMA, may differ by round-off.)
hbsph_run_test(run_pair_record_off_ny21 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/run_rtol_change_ny21 0
  --same-key ${HBSPH_RUN_OUT}/run_rtol_change_ny21 snes_iterations --same-key ${HBSPH_RUN_OUT}/run_rtol_change_ny21 ksp_iterations
  --equal visc_pair_record=false --max assemblies_from_record=0
  ARGS ${BENCH_DEFAULT} -ny 21 -max_steps 400 -ksp_rtol 1e-4 -visc_pair_record 0 FIXTURES_REQUIRED pair_record)
# -visc_stagnation_its (the newton preset's default 3, ratio 0.999): near the Bingham limit (11 rows,
# gd0 = 1e-8, 400 steps from rest) the first Newton solve of many steps creeps (||F|| lowered by 2e-5 of
# itself per iteration) until -snes_max_it; stopped after 3 such iterations, the continuation in the
# regularisation takes over at once. Its stages start from the step's initial guess either way, so the steps
# are those of the run without the test to the nonlinear tolerance (on 2 ranks the profiles differ by
# 1.7e-6 of each column's max: bound 1e-5; on 1 rank the same error to all 10 digits) with fewer Newton and
# GMRES iterations: on 2 ranks 3.08 against 4.72 Newton (25 against 53 GMRES) per step, on 1 rank 3.33 against 6.31
# (bounds 3.9 and 4.2); 12 stagnations (bound >= 1).
hbsph_run_test(run_stagnation_off_g1e8_ny11 2 CHECKS --min snes_per_step=4.2 --max stagnations=0 --equal visc_stagnation_its=0
  --equal status=\"ok\" ARGS ${BENCH_DEFAULT} -ny 11 -hb_gamma0 1e-8 -max_steps 400 -visc_stagnation_its 0 FIXTURES_SETUP stagnation_off)
hbsph_run_test(run_stagnation_g1e8_ny11 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/run_stagnation_off_g1e8_ny11 1e-5 --max snes_per_step=3.9
  --min stagnations=1 --equal visc_stagnation_its=3 --equal status=\"ok\"
  ARGS ${BENCH_DEFAULT} -ny 11 -hb_gamma0 1e-8 -max_steps 400 FIXTURES_REQUIRED stagnation_off)
# The start-up trial solve (src/preflight.c) leaves no trace: at gd0 = 1e-8 it fails with GAMG's default
# smoother, and its switch to SOR (set in the options database) used to carry over, so that the run started
# with SOR and reported 0 switches; now the first step fails and switches by itself (measured on 2 ranks:
# 1 switch; the build before the fix: 0).
hbsph_run_test(run_preflight_no_leak_g1e8_ny11 2 CHECKS --equal smoother_switches=1 --equal status=\"ok\"
  ARGS ${BENCH_DEFAULT} -ny 11 -hb_gamma0 1e-8 -max_steps 3 -checkpoint_interval 3 FIXTURES_SETUP switch_src)
# The smoother switch carried by a checkpoint (the run above's, at step 3), continued with another
# -visc_solver: the restart sets the SOR options for a scalar solve that the new preset makes only at its
# first set-up, after the command line is judged. Measured: the build before the fix refused it, "-scalar_mg_levels_ksp_type richardson: not used by
# this run" (exit 64; the Bingham cavity at N = 50 restarted with picard, docs/RESULTS.md); now it runs (the
# continued run counts no switch of its own: the smoother came with the checkpoint).
hbsph_run_test(restart_switch_other_solver 2 CHECKS --equal smoother_switches=0 --equal status=\"ok\" --equal steps=6
  ARGS ${BENCH_DEFAULT} -ny 11 -hb_gamma0 1e-8 -max_steps 6 -visc_solver picard
  -restart ${HBSPH_RUN_OUT}/run_preflight_no_leak_g1e8_ny11/checkpoint_00000003.h5 FIXTURES_REQUIRED switch_src)
hbsph_run_test(bad_stagnation_ratio 2 CHECKS "--fail=-visc_stagnation_ratio 1: allowed \\(0, 1\\)" ARGS ${BENCH_DEFAULT} -visc_stagnation_ratio 1)
hbsph_run_test(bad_stagnation_its 2 CHECKS "--fail=-visc_stagnation_its -1: allowed >= 0" ARGS ${BENCH_DEFAULT} -visc_stagnation_its -1)
# ... stable at 11 rows: to t = 16 s, twice the time at which, without the background pressure, the first
# fluid row next to each wall began to buckle (t = 8 s; failed solves from t = 10.8 s): no failed solve
# (the first one switches the AMG smoother) and the error within the band measured over t = 3-40 s
# (0.0198-0.0217; the model 0.0190): bound 0.025.
hbsph_run_test(run_default_ny11_t16 2 CHECKS --max err_l2_rel=0.025 --equal status=\"ok\" --max smoother_switches=0 --max continuation_stages=0
  --lattice ${HBSPH_RUN_OUT}/lattice_accurate_ny11.csv 5e-3
  ARGS ${BENCH_DEFAULT} -ny 11 -t_final 16 -steady_tol 0 FIXTURES_REQUIRED lattice_accurate_ny11)
# ... and independent of c0, a numerical parameter: at ten times the default c0 (106.67 m/s) the start-up to
# t = 1 s at 11 rows measured 0.0107 (at the default c0 0.0108). The background pressure was 5% of rho0 c0^2
# before, 569 Pa there (230 times the wall stress), and the error 0.082: the flow held back by the
# pressure's lattice forces (with n = 0.2, c0 = 341 m/s, it stopped the flow altogether). Bound 0.0125: the
# two c0 within 1e-4 of each other, plus the margin of run_default_ny11_t16.
hbsph_run_test(run_default_c0_x10 2 CHECKS --max err_l2_rel=0.0125 --max p_background=6.26 --equal status=\"ok\"
  ARGS ${BENCH_DEFAULT} -ny 11 -c0 106.67 -t_final 1 -steady_tol 0)
# -operators paper alone gives the paper's operators and no background pressure (the pins above)
hbsph_run_test(run_paper_defaults 2 CHECKS --equal operators=\"paper\" --equal shear_rate=\"particle\" --max p_background=0
  ARGS ${BENCH_DEFAULT} -ny 11 -operators paper -max_steps 5)
# Anderson's nonlinear preconditioner counts its residual evaluations over the run: PETSc's default cap of
# 10,000 stopped this run at step 2,499 (t = 4.17 s, 4 evaluations per step); the preset lifts it. On 2 ranks
# the first solve after a migration failed too (work vectors of the old layout), until each layout got its
# own shell DM.
hbsph_run_test(run_hb_anderson_t5 2 CHECKS --equal status=\"ok\" --min time=4.99 ARGS ${BENCH} -ny 11 -visc_solver anderson -t_final 5 -steady_tol 0)
hbsph_run_test(bad_operators 2 CHECKS "--fail=-operators" ARGS ${BENCH} -operators nope)
hbsph_run_test(bad_visc_operator 2 CHECKS "--fail=-visc_operator" ARGS ${BENCH} -visc_operator nope)

# The paper's literal fixed point at the convective time step: it must fail and say so (PHYSICS.md: it
# contracts only below the explicit viscous limit), leaving the last good state written.
hbsph_run_test(run_hb_fixedpoint_fails 2 CHECKS "--diverge=viscous solve failed.*explicit viscous limit"
  ARGS ${BENCH} -ny 11 -visc_solver fixedpoint -visc_retries 2 -t_final 0.1)
# ... and converges with the viscous limit in the time-step rule: dt = C_v rho0 h^2 / mu_max with
# mu_max = k gd0^(n-1) + tau0/gd0 = 515.81 Pa s (the plug), h = 0.075: 1.36314e-6 s (closed form, to 1e-4).
hbsph_run_test(run_hb_fixedpoint_viscous_dt 2 CHECKS --max dt_last=1.36328e-6 --min dt_last=1.36301e-6 --max snes_per_step=50
  ARGS ${BENCH} -ny 11 -visc_solver fixedpoint -dt_viscous_limit -visc_retries 0 -max_steps 40)

# 1 and 2 ranks give the same profile to round-off (different summation order; 1e-9 of the column max).
# The nonlinear and linear solves are converged tightly here, so that what remains is the summation order.
set(TIGHT -snes_rtol 1e-12 -ksp_rtol 1e-13 -snes_stol 0)
# For the comparison of iteration counts the nonlinear tolerance must stay clear of the residual's
# round-off floor (about 1e-13 here, where the default absolute tolerance sits: the last iteration then
# depends on the summation order, measured 615 against 616 Newton iterations): relative 1e-8 with no
# absolute tolerance, reached in 2 iterations every step on both, the second well below it (since
# -visc_rtol_change also 1e-8 of the step's change, which the first iteration does not reach either).
set(TIGHT_ITS -snes_rtol 1e-8 -snes_atol 0 -ksp_rtol 1e-13 -snes_stol 0)
hbsph_run_test(run_ranks1_ny11 1 ARGS ${BENCH} -ny 11 -max_steps 300 ${TIGHT_ITS} FIXTURES_SETUP ranks1)
hbsph_run_test(run_ranks2_ny11 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/run_ranks1_ny11 1e-9
  --same-key ${HBSPH_RUN_OUT}/run_ranks1_ny11 snes_iterations --same-key ${HBSPH_RUN_OUT}/run_ranks1_ny11 steps
  ARGS ${BENCH} -ny 11 -max_steps 300 ${TIGHT_ITS} FIXTURES_REQUIRED ranks1)
# ... and with each other partitioner on 2 ranks (another owner of each cell, another summation order only)
foreach(pt slab graph metis)
  hbsph_run_test(run_ranks2_${pt}_ny11 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/run_ranks1_ny11 1e-9
    ARGS ${BENCH} -ny 11 -max_steps 300 ${TIGHT_ITS} -partition ${pt} FIXTURES_REQUIRED ranks1)
endforeach()

# Bad input: refused before any work, naming the option and the allowed range, nothing written: --fail
# asserts the whole output is the one line "hbsph: error: ..." (rank 0 only), exit code 64 on every rank.
hbsph_run_test(bad_ny 2 CHECKS "--fail=-ny 3: allowed >= 5 \\(three fluid rows" ARGS ${BENCH} -ny 3)
hbsph_run_test(bad_hb_k 2 CHECKS "--fail=-hb_k -1: allowed > 0" ARGS ${BENCH} -hb_k -1)
hbsph_run_test(bad_hb_n 2 CHECKS "--fail=-hb_n 0: allowed > 0" ARGS ${BENCH} -hb_n 0)
hbsph_run_test(bad_tau0 2 CHECKS "--fail=-hb_tau0 -0\\.5: allowed >= 0" ARGS ${BENCH} -hb_tau0 -0.5)
hbsph_run_test(bad_gamma0 2 CHECKS "--fail=-hb_gamma0 0: allowed > 0" ARGS ${BENCH} -hb_gamma0 0)
hbsph_run_test(bad_rho0 2 CHECKS "--fail=-rho0 0: allowed > 0" ARGS ${BENCH} -rho0 0)
hbsph_run_test(bad_c0 2 CHECKS "--fail=-c0 -1: allowed > 0" ARGS ${BENCH} -c0 -1)
hbsph_run_test(bad_height 2 CHECKS "--fail=-height 0: allowed > 0" ARGS ${BENCH} -height 0)
hbsph_run_test(bad_t_final 2 CHECKS "--fail=-t_final -1: allowed > 0" ARGS ${BENCH} -t_final -1)
hbsph_run_test(bad_theta 2 CHECKS "--fail=-visc_theta 0\\.2: allowed \\[0\\.5, 1\\]" ARGS ${BENCH} -visc_theta 0.2)
hbsph_run_test(bad_scene 2 CHECKS "--fail=-scene nope: unknown; allowed .*poiseuille" ARGS ${BENCH} -scene nope)
hbsph_run_test(bad_rheology 2 CHECKS "--fail=-rheology nope: unknown; allowed herschel_bulkley, bingham" ARGS ${BENCH} -rheology nope)
hbsph_run_test(bad_solver 2 CHECKS "--fail=-visc_solver nope: allowed fixedpoint jacobi picard newton" ARGS ${BENCH} -visc_solver nope)
hbsph_run_test(bad_misspelled 2 CHECKS "--fail=-hb_kk 3: not used by this run \\(did you mean -hb_k\\?\\)" ARGS ${BENCH} -hb_kk 3)
hbsph_run_test(bad_options_file 2 CHECKS "--fail=-options_file .*no_such\\.opts: cannot be read" ARGS -options_file ${CMAKE_CURRENT_BINARY_DIR}/no_such.opts)
add_test(NAME bad_output_dir COMMAND ${HBSPH_RUN} --ranks 2 --out /proc/hbsph_nope "--fail=-output_dir /proc/hbsph_nope cannot be written" -- ${BENCH})
set_tests_properties(bad_output_dir PROPERTIES LABELS run TIMEOUT 120 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")
# An earlier run's results are not overwritten.
add_test(NAME bad_output_exists COMMAND ${HBSPH_RUN} --ranks 2 --keep-out --out ${HBSPH_RUN_OUT}/run_ranks1_ny11
  "--fail=already holds the results of an earlier run" -- ${BENCH} -ny 11 -max_steps 5)
set_tests_properties(bad_output_exists PROPERTIES LABELS run TIMEOUT 120 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}" FIXTURES_REQUIRED ranks1)

# Divergence: a deliberately unstable fixed time step is caught, named, and the last good state kept.
hbsph_run_test(run_diverges 2 CHECKS "--diverge=diverged.*(non-finite|density|crossed a wall|exceeds -mach_max)"
  ARGS ${BENCH} -ny 11 -rheology newtonian -viscous_scheme explicit -dt 0.05 -t_final 5)
# A run that grows while staying finite (n = 0.2 under Newton reaches 700x the exact speed, its CFL step
# shrinking with 1/|u|) is stopped by the Mach check: here the limit is set below the benchmark's own
# steady Mach number (0.6 / 10.67 = 0.056 at 11 rows), so the check must fire during start-up.
hbsph_run_test(run_diverges_mach 2 CHECKS "--diverge=diverged.*largest speed .* exceeds -mach_max 0.03"
  ARGS ${BENCH} -ny 11 -mach_max 0.03)
hbsph_run_test(bad_mach_max 2 CHECKS "--fail=-mach_max 0: allowed > 0" ARGS ${BENCH} -mach_max 0)

# Restart (tests/runs/restart_check.py): N steps with no checkpoint at all against K steps, a checkpoint,
# and a restart to step N. On the same ranks bitwise: profile.csv byte for byte, the same iteration counts,
# rebuilds and repartitions; at several checkpoint steps (just after the start, mid-way between rebuilds,
# late), resolutions (11, 21, 41 rows, 3D), solvers (Newton, Picard, explicit), operators (Morris walls,
# harmonic mean), 1 and 2 ranks, and a chain of restarts; a run writing checkpoints equals one that does not.
set(HBSPH_RESTART ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/restart_check.py --hbsph $<TARGET_FILE:hbsph> --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}")
function(hbsph_restart_test name)
  cmake_parse_arguments(T "" "" "CHECK;ARGS" ${ARGN})
  add_test(NAME ${name} COMMAND ${HBSPH_RESTART} --out ${HBSPH_RUN_OUT}/${name} ${T_CHECK} -- ${BENCH} ${T_ARGS})
  set_tests_properties(${name} PROPERTIES LABELS run TIMEOUT 900 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")
endfunction()
hbsph_restart_test(restart_ny11_step7 CHECK --steps 60 --at 7 --also-checkpointing ARGS -ny 11)
hbsph_restart_test(restart_ny11_1rank_step31 CHECK --ranks 1 --steps 60 --at 31 ARGS -ny 11)
hbsph_restart_test(restart_ny21_step120 CHECK --steps 200 --at 120 ARGS -ny 21)
hbsph_restart_test(restart_ny41_step17 CHECK --steps 40 --at 17 ARGS -ny 41)
hbsph_restart_test(restart_ny11_picard_step21 CHECK --steps 50 --at 21 ARGS -ny 11 -visc_solver picard)
hbsph_restart_test(restart_ny21_morris_step33 CHECK --steps 80 --at 33 ARGS -ny 21 -wall_velocity morris -visc_mean harmonic)
hbsph_restart_test(restart_ny21_explicit_step61 CHECK --steps 100 --at 61 ARGS -ny 21 -viscous_scheme explicit)
# ... and through the Newton preset's Picard fall-backs: the Bingham cavity at 16 x 16 (cavity_bingham_picard_fallback's
# case, fall-backs at steps 510 and 682), checkpoint at step 600, restart to 700 (the continued run makes
# the fall-back of step 682: picard_fallbacks 1 in each part): bitwise.
add_test(NAME restart_cavity_fallback_step600 COMMAND ${HBSPH_RESTART} --out ${HBSPH_RUN_OUT}/restart_cavity_fallback_step600 --steps 700 --at 600
  -- ${CAVB_PAPER} -progress_interval 0 -cavity_n 16)
set_tests_properties(restart_cavity_fallback_step600 PROPERTIES LABELS run TIMEOUT 900 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")
hbsph_restart_test(restart_3d_step9 CHECK --steps 20 --at 9 ARGS -ny 11 -dim 3 -lx 0.3)
# ... and a scene driven by gravity, whose energy balance (timeloop.c EnergyBalance) the checkpoint carries:
# the dam break at 10 across, checkpoint at step 137 of 300, the balance's summary keys equal.
add_test(NAME restart_dambreak_energy_step137 COMMAND ${HBSPH_RESTART} --out ${HBSPH_RUN_OUT}/restart_dambreak_energy_step137 --steps 300 --at 137
  --keys gravity_work,shift_gravity_work,kinetic_energy_gain,elastic_energy_initial,energy_excess_max,energy_excess_max_rel
  -- -options_file ${CMAKE_SOURCE_DIR}/inputs/dambreak.opts -dambreak_n 10)
set_tests_properties(restart_dambreak_energy_step137 PROPERTIES LABELS run TIMEOUT 900 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")
# ... a chain: restarted from a checkpoint that a restarted run wrote (the solver's state travels on).
add_test(NAME restart_chain COMMAND ${CMAKE_COMMAND} -E env bash -c "set -e; B='${MPIEXEC_EXECUTABLE} ${HBSPH_MPIFLAGS} -n 2 $<TARGET_FILE:hbsph> -options_file ${CMAKE_SOURCE_DIR}/inputs/poiseuille.opts -ny 21 -progress_interval 0'; D=${HBSPH_RUN_OUT}/restart_chain; rm -rf $D; $B -max_steps 90 -output_dir $D/straight >/dev/null; $B -max_steps 30 -checkpoint_interval 30 -output_dir $D/chain >/dev/null; $B -max_steps 60 -checkpoint_interval 30 -restart $D/chain/checkpoint_00000030.h5 -output_dir $D/chain >/dev/null; $B -max_steps 90 -restart $D/chain/checkpoint_00000060.h5 -output_dir $D/chain >/dev/null; cmp $D/straight/profile.csv $D/chain/profile.csv && echo 'passed: 0-30, 30-60, 60-90 equals 0-90 byte for byte'")
set_tests_properties(restart_chain PROPERTIES LABELS run TIMEOUT 900 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")
# On another number of ranks the checkpoint is read by global id and partitioned anew: only the summation
# order differs, so with the tight solves of run_ranks2_ny11 (TIGHT_ITS: the Newton iterations clear of
# the round-off floor, so their counts agree) the bound of 1 vs 2 ranks applies (1e-9 of the column max;
# measured 3.2e-11 and 6.6e-11), 2 -> 1 and 1 -> 2 ranks.
hbsph_restart_test(restart_2to1_ranks CHECK --ranks 2 --restart-ranks 1 --steps 60 --at 30 --tol 1e-9 ARGS -ny 11 ${TIGHT_ITS})
hbsph_restart_test(restart_1to2_ranks CHECK --ranks 1 --restart-ranks 2 --steps 60 --at 23 --tol 1e-9 ARGS -ny 21 ${TIGHT_ITS})

# A restart file that cannot continue this run is refused with a sentence that says why (rank 0 reads it,
# every rank refuses): not a file, not HDF5, a snapshot, HDF5 without /particles, another dimension,
# resolution, rheology, viscous operators, background pressure, density or cell grid.
hbsph_run_test(restart_source 2 ARGS ${BENCH} -ny 11 -max_steps 4 -checkpoint_interval 4 FIXTURES_SETUP restart_src)
set(CKPT ${HBSPH_RUN_OUT}/restart_source/checkpoint_00000004.h5)
set(SNAP ${HBSPH_RUN_OUT}/restart_source/snap_000000.h5)
foreach(c "missing|${HBSPH_RUN_OUT}/no_such.h5|cannot be read \\(No such file"
          "directory|${HBSPH_RUN_OUT}/restart_source|is a directory, not a checkpoint file"
          "options_file|${CMAKE_SOURCE_DIR}/inputs/poiseuille.opts|is not an hbsph checkpoint: not an HDF5 file"
          "snapshot|${SNAP}|is an hbsph snapshot, not a checkpoint")
  string(REPLACE "|" ";" c "${c}")
  list(GET c 0 tag)
  list(GET c 1 file)
  list(GET c 2 why)
  hbsph_run_test(bad_restart_${tag} 2 CHECKS "--fail=-restart .*: ${why}" ARGS ${BENCH} -ny 11 -restart ${file} FIXTURES_REQUIRED restart_src)
endforeach()
hbsph_run_test(bad_restart_dim 2 CHECKS "--fail=is a checkpoint of a 2D run: this run is 3D \\(-dim\\)" ARGS ${BENCH} -ny 11 -dim 3 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
hbsph_run_test(bad_restart_resolution 2 CHECKS "--fail=was written with dx = 0\\.05: this run has dx = 0\\.0416667" ARGS ${BENCH} -ny 13 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
hbsph_run_test(bad_restart_rheology 2 CHECKS "--fail=is a checkpoint of a herschel_bulkley run: this run is bingham \\(-rheology\\)" ARGS ${BENCH} -ny 11 -rheology bingham -restart ${CKPT} FIXTURES_REQUIRED restart_src)
hbsph_run_test(bad_restart_rho0 2 CHECKS "--fail=was written with -rho0 1: this run has 2" ARGS ${BENCH} -ny 11 -rho0 2 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
# ... other viscous operators or another background pressure: the checkpoint (the paper's operators) restarted
# with the scene's defaults (the accurate set and its background pressure) or another -p_background
hbsph_run_test(bad_restart_operators 2 CHECKS "--fail=was written with the viscous operators -shear_gradient sph -shear_rate particle -visc_operator morris -wall_velocity zero: this run has -shear_gradient corrected"
  ARGS ${BENCH_DEFAULT} -ny 11 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
# ... or another -shear_rate_norm: the checkpoint (the strain norm, unwritten as the default) with the gradient norm
hbsph_run_test(bad_restart_shear_rate_norm 2 CHECKS "--fail=-wall_velocity zero: this run has -shear_gradient sph -shear_rate particle -visc_operator morris -wall_velocity zero -shear_rate_norm gradient"
  ARGS ${BENCH} -ny 11 -shear_rate_norm gradient -restart ${CKPT} FIXTURES_REQUIRED restart_src)
hbsph_run_test(bad_restart_p_background 2 CHECKS "--fail=was written with -p_background 0: this run has 1" ARGS ${BENCH} -ny 11 -p_background 1 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
hbsph_run_test(bad_restart_skin 2 CHECKS "--fail=cells of the interaction reach: this run has .*give the same -skin" ARGS ${BENCH} -ny 11 -skin 3 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
# A restart with another viscous solver than the writer's (newton, the exact Jacobian) builds its own
# preconditioner instead of replaying the writer's set-ups (it failed: "The exact Jacobian was not set up").
hbsph_run_test(restart_other_solver 2 CHECKS --equal status=\"ok\" ARGS ${BENCH} -ny 11 -visc_solver picard -max_steps 8 -restart ${CKPT} FIXTURES_REQUIRED restart_src)
find_program(H5COPY h5copy)
if(H5COPY)
  add_test(NAME restart_foreign_source COMMAND ${CMAKE_COMMAND} -E env bash -c "rm -f ${HBSPH_RUN_OUT}/foreign.h5 && ${H5COPY} -i ${SNAP} -o ${HBSPH_RUN_OUT}/foreign.h5 -s /density -d /density")
  set_tests_properties(restart_foreign_source PROPERTIES LABELS run FIXTURES_REQUIRED restart_src FIXTURES_SETUP restart_foreign)
  hbsph_run_test(bad_restart_foreign_hdf5 2 CHECKS "--fail=is not an hbsph checkpoint: an HDF5 file without /particles" ARGS ${BENCH} -ny 11 -restart ${HBSPH_RUN_OUT}/foreign.h5 FIXTURES_REQUIRED restart_foreign)
endif()

# A kill during a write leaves every checkpoint under its final name complete, and the newest restarts.
add_test(NAME kill_during_write COMMAND ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/kill_during_write.py --hbsph $<TARGET_FILE:hbsph>
  --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}" --out ${HBSPH_RUN_OUT}/kill_during_write -- ${BENCH} -ny 11 -max_steps 100000)
set_tests_properties(kill_during_write PROPERTIES LABELS run TIMEOUT 300 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")

# valgrind: no leak or invalid access of hbsph's own on a short run (explicit and implicit paths).
foreach(scheme explicit implicit)
  add_test(NAME valgrind_${scheme} COMMAND ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/valgrind_leaks.py --hbsph $<TARGET_FILE:hbsph>
    --out ${HBSPH_RUN_OUT}/valgrind_${scheme} -- ${BENCH} -ny 11 -max_steps 8 -viscous_scheme ${scheme} -checkpoint_interval 4)
  set_tests_properties(valgrind_${scheme} PROPERTIES LABELS memcheck TIMEOUT 600 ENVIRONMENT "${HBSPH_RUN_ENV}")
endforeach()
hbsph_run_test(bad_lx 2 CHECKS "--fail=Periodic extent .* is shorter than the interaction reach" ARGS ${BENCH} -ny 11 -lx 0.05)
# -lx 1e300 overflowed the count of spacings (a float-to-int cast): refused before it
hbsph_run_test(bad_lx_huge 2 CHECKS "--fail=-lx 1e300: allowed < 1e9 spacings" ARGS ${BENCH} -ny 11 -lx 1e300)

# The scene interface (issue 11) kept the Poiseuille results: short runs against profiles pinned from the
# commit before it (tests/data/pin_poiseuille/README.md), with that commit's density update
# (-time_integrator euler): to round-off explicit (bit for bit until 2026-12-23, see below), to the solver's
# tolerance implicit.
set(PIN ${CMAKE_SOURCE_DIR}/tests/data/pin_poiseuille)
set(PINARGS ${BENCH} -ny 11 -time_integrator euler)
# Bit for bit until the power-law factor's fast path (issue 15: g^(-1/2) as 1/sqrt(g), within an ulp of
# pow(); HbsphFlowPower, test_rheology): measured 3.2e-16 (hb) and 2.8e-17 (morris) of the column maximum
# after it; bound 1e-12 as in 3D, round-off.
hbsph_run_test(pin_poiseuille_explicit_hb 2 CHECKS --same-profile ${PIN}/explicit_hb 1e-12 ARGS ${PINARGS} -viscous_scheme explicit -max_steps 300)
hbsph_run_test(pin_poiseuille_explicit_morris 2 CHECKS --same-profile ${PIN}/explicit_morris 1e-12
  ARGS ${PINARGS} -viscous_scheme explicit -wall_velocity morris -visc_mean harmonic -max_steps 300)
# The paper's explicit path bit for bit: the same run with n = 0.6 (pow(), not a fast path of the power-law
# factor) against main's commit 387c09b (tests/data/pin_poiseuille/README.md).
hbsph_run_test(pin_poiseuille_explicit_hb_n06 2 CHECKS --same-profile ${PIN}/explicit_hb_n06 0 ARGS ${PINARGS} -viscous_scheme explicit -max_steps 300 -hb_n 0.6)
# In 3D the particle order along the Morton curve and the curve partition (issue 15) change the order in
# which the pair sums add up: measured 5.5e-16 of the column maximum (pin_poiseuille_explicit_hb_n06 stays bit for bit); bound
# 1e-12, round-off.
hbsph_run_test(pin_poiseuille_explicit_3d 2 CHECKS --same-profile ${PIN}/explicit_3d 1e-12 ARGS ${PINARGS} -viscous_scheme explicit -dim 3 -lx 0.3 -max_steps 30)
hbsph_run_test(pin_poiseuille_implicit 2 CHECKS --same-profile ${PIN}/implicit_tight 1e-9 ARGS ${PINARGS} -max_steps 100 ${TIGHT})

# Moving walls: plane Couette flow (upper wall sliding at U, no pressure gradient) has the linear profile
# u = U y/H for any rheology (uniform stress). Newtonian (explicit: its viscous limit is above the
# acoustic step), 21 rows, to steady state: measured
# 0.0041 with walls at rest (the effective wall half a spacing off, as in PHYSICS.md's layout note) and
# 2.5e-4 with -wall_velocity morris; bounds 0.006 and 5e-4. The benchmark's Herschel-Bulkley fluid
# yields everywhere (stress k (U/H)^n + tau0 = 1.21 Pa > tau0) and shears uniformly too: measured 0.0015
# (walls at rest), bound 0.0025.
hbsph_run_test(run_couette_newtonian_ny21 2 CHECKS --max err_l2_rel=0.006 --equal steady=true
  ARGS ${BENCH} -ny 21 -dpdx 0 -upper_wall_speed 1 -rheology newtonian -hb_k 0.1 -viscous_scheme explicit)
hbsph_run_test(run_couette_morris_ny21 2 CHECKS --max err_l2_rel=5e-4 --equal steady=true
  ARGS ${BENCH} -ny 21 -dpdx 0 -upper_wall_speed 1 -rheology newtonian -hb_k 0.1 -wall_velocity morris -viscous_scheme explicit)
hbsph_run_test(run_couette_hb_ny21 2 CHECKS --max err_l2_rel=0.0025 --equal steady=true ARGS ${BENCH} -ny 21 -dpdx 0 -upper_wall_speed 1)

# A free-slip upper wall (-upper_wall_slip, HBSPH_KIND_SLIP_WALL): the profile is the lower half of the
# channel of height 2 H, the incline's closed form. The benchmark's fluid at H = 0.25 m, 11 rows (9 fluid
# rows, dx = H/9.5), to steady state, 2 ranks. Measured (docs/RESULTS.md "A free-slip wall"): 0.0078 with the
# scene's default (accurate) operators under the newton preset and under picard (the same steady state
# to 1e-8), 0.0038 Newtonian (k = 0.5), 0.0107 Newtonian with explicit viscosity (its steady criterion
# stops on the pressure noise of the smaller step: 0.0088 at t = 20), 0.146 with the paper's operators
# (their benchmark error at the equivalent 21 rows is 0.132); bounds 1.3 times the measured values.
set(SLIP ${BENCH_DEFAULT} -height 0.25 -ny 11 -upper_wall_slip)
hbsph_run_test(run_poiseuille_slip_ny11 2 CHECKS --max err_l2_rel=0.010 --equal steady=true --equal upper_wall_slip=true ARGS ${SLIP})
hbsph_run_test(run_poiseuille_slip_picard_ny11 2 CHECKS --max err_l2_rel=0.010 --equal steady=true ARGS ${SLIP} -visc_solver picard)
hbsph_run_test(run_poiseuille_slip_newtonian_ny11 2 CHECKS --max err_l2_rel=0.005 --equal steady=true ARGS ${SLIP} -rheology newtonian -hb_k 0.5)
hbsph_run_test(run_poiseuille_slip_explicit_ny11 2 CHECKS --max err_l2_rel=0.014 --equal steady=true ARGS ${SLIP} -rheology newtonian -hb_k 0.5 -viscous_scheme explicit)
hbsph_run_test(run_poiseuille_slip_paper_ny11 2 CHECKS --max err_l2_rel=0.19 --equal steady=true ARGS ${SLIP} -operators paper)
hbsph_run_test(bad_upper_wall_slip_speed 2 CHECKS "--fail=-upper_wall_slip and -upper_wall_speed 1 exclude each other" ARGS ${BENCH} -upper_wall_slip -upper_wall_speed 1)

# Scene options belong to their scene: given to another scene they are refused by name before any work;
# -help lists every scene's options under its name. (The patterns match the message's ";" with ".": a ";"
# in a CMake argument splits it into two.)
hbsph_run_test(bad_option_of_other_scene 2 CHECKS "--fail=-cavity_n 30 is an option of scene cavity. this run's scene is poiseuille" ARGS ${BENCH} -cavity_n 30)
hbsph_run_test(bad_option_of_poiseuille 2 CHECKS "--fail=-ny 21 is an option of scene poiseuille. this run's scene is cavity" ARGS -scene cavity -ny 21)
hbsph_run_test(help_lists_scenes 2 CHECKS --no-summary "--expect=Scene poiseuille:[^\\n]*\\n *-ny " "--expect=Scene cavity:[^\\n]*\\n *-cavity_length "
  "--expect=-cavity_lid <" "--expect=-cavity_reference <" ARGS ${BENCH} -help)

# The lid-driven cavity (issue 11): bad input refused before any work with the option named.
hbsph_run_test(bad_cavity_lid 2 CHECKS "--fail=-cavity_lid 0: allowed > 0" ARGS -scene cavity -cavity_lid 0)
hbsph_run_test(bad_cavity_n 2 CHECKS "--fail=-cavity_n 5: allowed >= 6" ARGS -scene cavity -cavity_n 5)
hbsph_run_test(bad_cavity_bn 2 CHECKS "--fail=-cavity_bn -1: allowed >= 0" ARGS -scene cavity -rheology bingham -cavity_bn -1)
hbsph_run_test(bad_cavity_bn_newtonian 2 CHECKS "--fail=-cavity_bn 5\\.? needs a rheology with a yield stress" ARGS -scene cavity -rheology newtonian -cavity_bn 5)
hbsph_run_test(bad_cavity_bn_tau0 2 CHECKS "--fail=-cavity_bn 5\\.? and -hb_tau0 both set the yield stress" ARGS -scene cavity -rheology bingham -cavity_bn 5 -hb_tau0 1)
hbsph_run_test(bad_cavity_reference 2 CHECKS "--fail=-cavity_reference .*no_such.csv cannot be read" ARGS -scene cavity -cavity_reference ${CMAKE_CURRENT_BINARY_DIR}/no_such.csv)
# Reference files that are not (src/reference.c, shared by the scenes): a bad row and a wrong header, the
# line named and the file's name kept whole in the one-line form (it once lost "bad_row.csv"'s dot).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_row.csv "# a comment\nline,x,y,ux,uy\nvertical,0.5,0.5,abc,\n")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_header.csv "T,Q\n0.4,1.1\n")
hbsph_run_test(bad_cavity_reference_row 2 CHECKS "--fail=-cavity_reference .*/bad_row\\.csv: line 3 is not 'vertical,x,y,ux,' or 'horizontal,x,y,,uy' with finite numbers"
  ARGS -scene cavity -cavity_reference ${CMAKE_CURRENT_BINARY_DIR}/bad_row.csv)
hbsph_run_test(bad_dambreak_reference_header 2 CHECKS "--fail=-dambreak_reference .*/bad_header\\.csv: line 1 is not the header T,Z"
  ARGS -options_file ${CMAKE_SOURCE_DIR}/inputs/dambreak.opts -dambreak_reference ${CMAKE_CURRENT_BINARY_DIR}/bad_header.csv)

# 1 and 2 ranks agree to round-off on the cavity (explicit, 300 steps of 16 x 16, the lid moving):
# measured 7.9e-14 of the column maximum; the 1e-9 bound of run_ranks2_ny11.
set(CAVITY -options_file ${CMAKE_SOURCE_DIR}/inputs/cavity.opts -progress_interval 0)
hbsph_run_test(cavity_ranks1 1 ARGS ${CAVITY} -cavity_n 16 -max_steps 300 FIXTURES_SETUP cavity1)
hbsph_run_test(cavity_ranks2 2 CHECKS --same-profile ${HBSPH_RUN_OUT}/cavity_ranks1 1e-9 --same-csv centreline.csv ${HBSPH_RUN_OUT}/cavity_ranks1 1e-9
  ARGS ${CAVITY} -cavity_n 16 -max_steps 300 FIXTURES_REQUIRED cavity1)
# Re = 100 against Ghia et al.'s 30 interior points, coarse: 16 x 16 to t = 8 (the vortex set up, not yet
# steady), centrelines averaged from t = 6: measured RMS deviation 0.0459 (largest 0.127); bound 0.055 (the
# run is deterministic on a machine; the margin covers other compilers' round-off growing in the
# particles' mixing). The resolution study (docs/RESULTS.md) goes to N = 100.
# Steady state of the Re = 100 cavity at 25 x 25 from the windowed criterion of inputs/cavity.opts (the mean
# RMS velocity over windows of 2 s) before t_final = 60: measured steady at t = 34.2 on 2 ranks, 20.1 on 1
# (when the noise of the circulating particles lets two windows pass depends on the summation order);
# sampled without windows, the RMS velocity fluctuates by more than the tolerance and the run was not
# steady by t = 38. Then 5 s of averaged centrelines: RMS deviation from Ghia et al. 0.0243 (1 rank
# 0.0239): bound 0.028, the margin as for cavity_ghia_n16.
hbsph_run_test(cavity_steady_n25 2 CHECKS --equal steady=true --max reference_rms=0.028 --equal status=\"ok\"
  ARGS ${CAVITY} -cavity_n 25 -cavity_reference ${CMAKE_SOURCE_DIR}/tests/data/ghia1982_re100.csv)
hbsph_run_test(cavity_ghia_n16 2 CHECKS --max reference_rms=0.055 --min average_samples=50 --equal status=\"ok\"
  ARGS ${CAVITY} -cavity_n 16 -t_final 8 -cavity_average_from 6 -cavity_reference ${CMAKE_SOURCE_DIR}/tests/data/ghia1982_re100.csv)
# The Bingham cavity in the creeping-flow limit (inputs/cavity-bingham.opts), coarse: Bn = 10 at 12 x 12 with
# gd0 = 0.1 (at this resolution the paper's particle shear rate sees no plug with a tighter gd0: 0 unyielded
# at gd0 = 1e-2 and 1e-3, docs/RESULTS.md "Bingham cavity"), steady from windows of 0.05 s (5 viscous times
# rho L^2 / mu) changing by less than 10% per second. Measured, 1 and 2 ranks bitwise alike: steady at
# t = 0.25, unyielded fraction 0.118, kinetic energy 8.35e-3, 2.00 Newton iterations per step. Run on
# without the criterion the particles keep rearranging: over t = 0.3 .. 1.2 the fraction takes 0.076 ..
# 0.132 and the energy 8.34e-3 .. 9.78e-3. Bands: the fraction's range widened by two particles
# (2/144 = 0.014), [0.06, 0.16]; the energy within 8% of the measured 8.35e-3, [7.7e-3, 9.0e-3], which
# excludes the Bingham number off by sqrt(2) either way (measured: Bn = 7.07 energy 9.94e-3, fraction
# 0.097; Bn = 14.1 energy 7.02e-3, fraction 0.146).
hbsph_run_test(cavity_bingham_n12 2 CHECKS --equal steady=true --equal status=\"ok\" --min unyielded_fraction=0.06 --max unyielded_fraction=0.16
  --min kinetic_energy=7.7e-3 --max kinetic_energy=9.0e-3
  ARGS ${CAVB_PAPER} -progress_interval 0 -cavity_n 12 -hb_gamma0 0.1 -t_final 2
  -steady_window 0.05 -steady_interval 10 -steady_tol 0.1 -steady_average 0.05)
# The Bingham cavity against published profiles: u on the vertical centreline at Bi = tau0 L/(mu U) = 5
# (-cavity_bn 5 sqrt(2)) against Bleyer et al. 2015's 99 interior points (tests/data/bleyer2015_cavity_bi5.csv),
# 12 x 12, the inputs' accurate operators with the Bercovier-Engelman regularisation (docs/RESULTS.md "against Bleyer").
# Measured: RMS 0.0591, steady at t = 0.30 (the inputs' gradient norm since 2026-12-24; 1 and 2 ranks alike);
# with the strain norm 0.0582 at t = 0.25 (the paper's operators with bi-viscosity 0.0588; at N = 25 0.044
# against 0.075). Bound 0.07, the measured value plus 20% for the steady window's sampling; the
# profile of Bi = 2 lies 0.046 from Bi = 5's and the Newtonian one 0.113, so a yield stress off by a factor
# of sqrt(2) or missing fails it.
hbsph_run_test(cavity_bleyer_bi5_n12 2 CHECKS --equal steady=true --equal status=\"ok\" --max reference_rms=0.07 --equal reference_points=99
  ARGS -options_file ${CMAKE_SOURCE_DIR}/inputs/cavity-bingham.opts -progress_interval 0 -cavity_n 12 -cavity_bn 7.0710678 -t_final 2 -steady_window 0.05 -steady_interval 10
  -steady_tol 0.1 -steady_average 0.05 -cavity_reference ${CMAKE_SOURCE_DIR}/tests/data/bleyer2015_cavity_bi5.csv)
# ... and at 25 x 25, where the inputs' gradient norm (-shear_rate_norm gradient) is what keeps it right and
# robust: measured RMS 0.0361 and no Picard fall-back, steady at t = 0.40 (1 and 2 ranks alike; 41 s on 1);
# with the rate of strain (-shear_rate_norm strain, the inputs' until 2026-12-24) 0.0440 after 41 Picard
# fall-backs (1 rank, 240 s). Bound 0.043, the measured value plus 20% as above, just below the strain
# norm's; no fall-back, which is what tells the norms apart.
hbsph_run_test(cavity_bleyer_bi5_n25 2 CHECKS --equal steady=true --equal status=\"ok\" --max reference_rms=0.043 --equal reference_points=99
  --equal picard_fallbacks=0 --equal shear_rate_norm=\"gradient\"
  ARGS -options_file ${CMAKE_SOURCE_DIR}/inputs/cavity-bingham.opts -progress_interval 0 -cavity_n 25 -cavity_bn 7.0710678 -t_final 2 -steady_window 0.05 -steady_interval 10
  -steady_tol 0.1 -steady_average 0.05 -cavity_reference ${CMAKE_SOURCE_DIR}/tests/data/bleyer2015_cavity_bi5.csv)
# The Picard fall-back of the Newton preset (-visc_picard_fallback, default 1000 iterations): the Bingham
# cavity at 16 x 16, Bn = 10, gd0 = 1e-3, 700 steps. Measured without it (-visc_picard_fallback 0): Newton
# fails at steps 510, 682, 683, 697 (continuation does not apply: gd0 is already -visc_continuation_gamma0),
# 709 solves for 700 steps, dt cut to 3.7e-6; with it: 2 fall-backs (so Newton failed twice), 700 solves
# (no step cut), dt 8.2e-5.
set(CAVB16 ${CAVB_PAPER} -progress_interval 0 -cavity_n 16 -max_steps 700)
hbsph_run_test(cavity_bingham_picard_fallback 2 CHECKS --equal status=\"ok\" --equal solves=700 --min picard_fallbacks=1 ARGS ${CAVB16})
hbsph_run_test(bad_picard_fallback 2 CHECKS "--fail=-visc_picard_fallback -1: allowed >= 0" ARGS ${BENCH} -visc_picard_fallback -1)
hbsph_run_test(bad_picard_fallback_picard 2 CHECKS "--fail=-visc_picard_fallback 5 needs -visc_solver newton with a Jacobian other than the Picard matrix: allowed 0 here" ARGS ${BENCH} -visc_solver picard -visc_picard_fallback 5)
# The exact Jacobian exists for the paper's operators and the operator options with the pair shear rate;
# the assembled one for the paper's only: other requests are refused before any work.
hbsph_run_test(bad_visc_jacobian_exact_deconvolved 2 CHECKS "--fail=-visc_jacobian exact needs the paper's operators or -shear_rate pair with -shear_gradient corrected\\|sph: allowed picard, mf"
  ARGS ${BENCH} -operators accurate -shear_gradient deconvolved -visc_jacobian exact)
hbsph_run_test(bad_visc_jacobian_assembled_accurate 2 CHECKS "--fail=-visc_jacobian assembled needs the paper's operators \\(-operators paper\\): allowed picard, mf, exact"
  ARGS ${BENCH} -operators accurate -visc_jacobian assembled)
# Derived quantities and memory refused before any work (src/preflight.c), one line, nothing written.
hbsph_run_test(bad_height_huge 2 CHECKS "--fail=kernel h 7\\.5e\\+298 is out of range" ARGS ${BENCH} -height 1e300)
hbsph_run_test(bad_c0_huge 2 CHECKS "--fail=c0 1e\\+200 is out of range: the Tait stiffness rho0 c0\\^2/gamma = inf must be finite" ARGS ${BENCH} -c0 1e200)
hbsph_run_test(bad_dt_below_floor 2 CHECKS "--fail=-dt 1e-13: allowed >= -dt_floor 1e-12" ARGS ${BENCH} -dt 1e-13)
hbsph_run_test(bad_first_dt 2 CHECKS "--fail=first time step 5\\.55869e-36 is out of range: allowed >= -dt_floor 1e-12" ARGS ${BENCH} -viscous_scheme explicit -hb_k 1e30)
# -ny 100000000 made a run allocate 1.5 GB in 15 s and go on: 1.2e9 particles are more than PETSc's 32-bit
# indices hold. Memory: the estimate (101 MB at 11 rows on 2 ranks: 2 x 50 MB + 180 x 4580 B) against a
# limit of 10 MB given in MiB.
hbsph_run_test(bad_ny_huge 2 CHECKS "--fail=particle count 1\\.2e\\+09 is out of range: allowed <= 1\\.07e\\+09" ARGS ${BENCH} -ny 100000000)
hbsph_run_test(bad_memory_limit 2 CHECKS "--fail=particle count 180 is out of range: the run needs about 101 MB on a node .* the node has 10 MB \\(-memory_limit\\); .*-memory_limit 0 to run anyway" ARGS ${BENCH} -ny 11 -memory_limit 9.5367431640625)
hbsph_run_test(bad_memory_limit_value 2 CHECKS "--fail=-memory_limit -1: allowed >= 0 MiB" ARGS ${BENCH} -memory_limit -1)
# PETSc options: a value PETSc cannot read, one it reads but fails with in a solve (refused by the trial
# solve on the initial state), and one that would crash PETSc's GMRES.
hbsph_run_test(bad_petsc_value 2 CHECKS "--fail=-snes_rtol abc: not a number" ARGS ${BENCH} -snes_rtol abc)
hbsph_run_test(bad_petsc_type 2 CHECKS "--fail=-ksp_type nope: not a KSP type" ARGS ${BENCH} -ksp_type nope)
hbsph_run_test(bad_petsc_in_solve 2 CHECKS "--fail=the implicit viscous solve fails on the initial state with the solver options given \\(-snes_max_it -4\\)" ARGS ${BENCH} -snes_max_it -4)
hbsph_run_test(bad_gmres_restart 2 CHECKS "--fail=-ksp_gmres_restart 100000000: allowed 1 to 10000" ARGS ${BENCH} -ksp_gmres_restart 100000000)
hbsph_run_test(bad_no_value 2 CHECKS "--fail=-hb_k: needs a value" ARGS ${BENCH} -hb_k)
hbsph_run_test(bad_misspelled_petsc 2 CHECKS "--fail=-snes_rtoll 1e-3: not used by this run \\(did you mean -snes_rtol\\?\\)" ARGS ${BENCH} -snes_rtoll 1e-3)

# The memory estimate (one place: src/preflight.c) against the peak resident memory of the run, 1 rank,
# 81 rows x 294 columns (24,990 particles, where the particles outweigh the fixed cost). Measured ratios
# 1.09 (explicit) and 0.92 (implicit); the calibration's spread over sizes is 5-10%: bounds 0.8 and 1.25.
# Not in the sanitizer build: AddressSanitizer's shadow memory and quarantine inflate the resident memory
# (the estimate is of the release build's), so there the ratio measures ASan, not hbsph.
if(NOT HBSPH_SANITIZE)
  foreach(scheme explicit implicit)
    hbsph_run_test(memory_estimate_${scheme} 1 CHECKS --ratio memory_estimate_bytes/memory_peak_bytes=0.8:1.25
      ARGS ${BENCH} -ny 81 -lx 1.8375 -viscous_scheme ${scheme} -max_steps 5)
  endforeach()
endif()

# The error contract on 2 ranks (tests/runs/errors_driver.c): one line and exit code 64 on every rank for
# a refusal, PETSc's full trace for an internal failure, no hang when one rank alone refuses.
add_executable(errors_driver ${CMAKE_CURRENT_SOURCE_DIR}/runs/errors_driver.c)
target_link_libraries(errors_driver PRIVATE hbsph_core)
add_test(NAME errors_contract COMMAND ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/errors_contract.py --driver $<TARGET_FILE:errors_driver>
  --hbsph $<TARGET_FILE:hbsph> --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}" --source ${CMAKE_SOURCE_DIR} --out ${HBSPH_RUN_OUT}/errors_contract)
set_tests_properties(errors_contract PROPERTIES LABELS run TIMEOUT 600 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")

# Options files that include others, from another directory, an installed tree and a user's copy.
add_test(NAME options_files COMMAND ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/options_files.py --hbsph $<TARGET_FILE:hbsph>
  --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}" --source ${CMAKE_SOURCE_DIR} --cmake ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --out ${HBSPH_RUN_OUT}/options_files)
set_tests_properties(options_files PROPERTIES LABELS run TIMEOUT 600 ENVIRONMENT "${HBSPH_RUN_ENV}")


# The fuzzed command line (tests/runs/fuzz.py): seeded random option sets, each a clean refusal or a run
# that stops normally. HBSPH_FUZZ_CASES cases (200; fewer in the sanitizer build, which is slower), more
# with -DHBSPH_FUZZ_CASES=N or HBSPH_FUZZ_CASES=N at run time; HBSPH_FUZZ_SEED picks another seed.
if(HBSPH_SANITIZE)
  set(HBSPH_FUZZ_CASES 100 CACHE STRING "Fuzzed command lines in ctest")
else()
  set(HBSPH_FUZZ_CASES 200 CACHE STRING "Fuzzed command lines in ctest")
endif()
add_test(NAME fuzz_command_line COMMAND ${PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/runs/fuzz.py --hbsph $<TARGET_FILE:hbsph>
  --mpiexec ${MPIEXEC_EXECUTABLE} "--mpiflags=${HBSPH_MPIFLAGS}" --source ${CMAKE_SOURCE_DIR} --out ${HBSPH_RUN_OUT}/fuzz --cases ${HBSPH_FUZZ_CASES})
set_tests_properties(fuzz_command_line PROPERTIES LABELS run TIMEOUT 1800 PROCESSORS 2 ENVIRONMENT "${HBSPH_RUN_ENV}")

# Free-surface scenes (issue 12). Every existing scene runs exactly as before with the free surface off:
# the pin_poiseuille tests above, and the cavity against runs of main's commit 114de66 (before issue 12,
# tests/data/pin_cavity/README.md): to round-off explicit, to the solver's tolerance implicit.
set(PINC ${CMAKE_SOURCE_DIR}/tests/data/pin_cavity)
set(CAV -options_file ${CMAKE_SOURCE_DIR}/inputs/cavity.opts -progress_interval 0 -cavity_n 12)
# Explicit: bit for bit until issue 15's pair loops (a pair entering the support joins its row's active
# pairs at the end, so the cavity's moving particles sum in another order): measured 1.5e-13 of the
# column max after it (gammadot), bound 1e-11 (round-off; pin_poiseuille_explicit_hb_n06 above stays bitwise).
hbsph_run_test(pin_cavity_explicit 2 CHECKS --same-profile ${PINC}/explicit 1e-11 --same-csv centreline.csv ${PINC}/explicit 1e-11 ARGS ${CAV} -max_steps 300)
hbsph_run_test(pin_cavity_implicit 2 CHECKS --same-profile ${PINC}/implicit_tight 1e-9 --same-csv centreline.csv ${PINC}/implicit_tight 1e-9
  ARGS ${CAV} -rheology bingham -cavity_bn 10 -viscous_scheme implicit -max_steps 50 ${TIGHT})
set(FS ${CMAKE_SOURCE_DIR}/inputs)
set(MM ${CMAKE_SOURCE_DIR}/tests/data/martin_moyce_1952_n2.csv)
# A tank at rest, 10 rows, for 141 acoustic times H/c0 (the scene's default t_final 10 sqrt(H/g)): the floor
# pressure within 1% of rho0 g H (the issue's bound; measured 1.0070, largest local deviation 0.73%) and
# max |u| over the run below 0.06 sqrt(g H) (measured 0.038 at 10 rows, 0.027 at 20: the start-up
# transient of the truncated kernel at the surface; bound 1.5 times the measured value).
hbsph_run_test(run_tank_at_rest 2 CHECKS --max floor_pressure_rel=1.01 --min floor_pressure_rel=0.99 --max u_max_run_rel=0.06
  --equal status=\"ok\" --min acoustic_times=140 ARGS -options_file ${FS}/tank.opts -tank_n 10 -progress_interval 0)
# A Herschel-Bulkley layer down a 30-degree incline, 10 rows, to t = 1 s (five viscous times h^2 rho0/mu)
# against the closed form (the channel's half profile with G = rho0 g sin(alpha)). With the scene's default
# operators (the accurate set): measured 0.0078 at t = 1 s and 0.0081-0.0092 over t = 1-1.5 s (pressure
# noise): bound 0.012 (1.3 times the largest).
hbsph_run_test(run_incline_n10 2 CHECKS --max err_l2_rel=0.012 --equal status=\"ok\" --equal operators=\"accurate\" --max p_background=0
  ARGS -options_file ${FS}/incline.opts -t_final 1 -steady_tol 0 -progress_interval 0)
# ... with the paper's operators: the error is flat from t = 0.6 s (0.1197, 0.1149 at 0.9 s, then 0.115-0.117
# as pressure noise comes and goes): bound 0.125, below the channel's own error at the equivalent 21 rows
# (0.1323, the same operators).
hbsph_run_test(run_incline_paper_n10 2 CHECKS --max err_l2_rel=0.125 --equal status=\"ok\"
  ARGS -options_file ${FS}/incline.opts -operators paper -t_final 1 -steady_tol 0 -progress_interval 0)
# Dam break, 10 particles across a, to T = 2 (t = 0.143 s) against Martin & Moyce's first 7 points: the
# SPH surge leads the measured one by a delay of the experiment's start (its gate took time to open):
# with the run's clock offset by the best T0 (0.211 here; 0.24-0.28 over all 15 points at 10-40 across,
# docs/RESULTS.md) the RMS deviation is 0.0375 in Z (2 ranks), bound 0.06; unshifted, the largest deviation
# is 0.339 (at T = 1.83), bound 0.40. (The bound was 0.25 on the deviation of 0.219 that the density from
# the shifted particles' transport velocity gave, a scheme that creates energy at 20 particles across and
# more: run_dambreak_energy_*.)
hbsph_run_test(run_dambreak_n10 2 CHECKS --max reference_max=0.40 --max reference_rms_shifted=0.06 --min reference_points=7 --equal front_reached_end=false
  --equal status=\"ok\" ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -dambreak_reference ${MM} -t_final 0.143 -progress_interval 0)
# The energy balance of the dam break, 20 particles across a, to T = 3.5 (t = 0.25 s): the kinetic and elastic
# energy gained exceed the work of gravity on the flow by at most the discretisation's error in a fluid that
# dissipates (timeloop.c EnergyBalance). Measured with the inputs' -shift_continuity flow: largest excess
# 0.081, 0.033 and 0.009 times E0 (the elastic energy of the column's start, 0.0322 J/m) at 10, 20 and 40
# particles across on 1 rank (0.033 at 20 and 0.020 at 40 on 2 ranks: the surge is sensitive to round-off,
# below): bound 0.1 E0. With the density from the shifted particles' transport velocity (the
# inputs' choice until 2026-12-24) the excess was 12.5 E0 at 20 across and 200 E0 at 40, where the surge broke
# into spray; the second case holds the check to catching it (bound: at least 5 E0).
hbsph_run_test(run_dambreak_energy_n20 2 CHECKS --ratio energy_excess_max/elastic_energy_initial=0:0.1 --equal shift_continuity=\"flow\"
  --equal status=\"ok\" ARGS -options_file ${FS}/dambreak.opts -dambreak_n 20 -progress_interval 0)
hbsph_run_test(run_dambreak_energy_transport_n20 2 CHECKS --ratio energy_excess_max/elastic_energy_initial=5:1e9 --equal shift_continuity=\"transport\"
  --equal status=\"ok\" ARGS -options_file ${FS}/dambreak.opts -dambreak_n 20 -shift_continuity transport -progress_interval 0)
# The same on 1 and 2 ranks for 270 steps (T = 0.7): the front history equal to round-off (measured: equal).
# The surge is sensitive to round-off: with the inputs' -shift_continuity flow the positions of 1 and 2 ranks
# part from step 110 on (1e-13 m) and differ by 1.1e-5 m (1e-3 dx) at step 270, by up to 4 cm at T = 3.5;
# with the transport velocity from step 400 on, 2 cm at T = 3.5. The front is the foremost particle's.
hbsph_run_test(run_dambreak_ranks1 1 ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -t_final 0.05 -progress_interval 0 FIXTURES_SETUP db_ranks1)
hbsph_run_test(run_dambreak_ranks2 2 CHECKS --same-csv front.csv ${HBSPH_RUN_OUT}/run_dambreak_ranks1 1e-9
  --same-key ${HBSPH_RUN_OUT}/run_dambreak_ranks1 n_free_surface --same-key ${HBSPH_RUN_OUT}/run_dambreak_ranks1 steps
  ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -t_final 0.05 -progress_interval 0 FIXTURES_REQUIRED db_ranks1)
# A coarse Bingham slump (10 rows, tau' = 0.2) comes to rest (kinetic energy below 1e-3 of its peak,
# measured at t = 0.30 s) on the floor, clear of its end; slump ratio measured 0.429 (Pashias 0.233: the
# plane-strain block at this coarse resolution; docs/RESULTS.md): bounds 0.3 .. 0.55.
hbsph_run_test(run_slump_n10 2 CHECKS --equal at_rest=true --equal floor_end_reached=false --equal status=\"ok\"
  --max t_rest=1 --min slump_ratio=0.3 --max slump_ratio=0.55 ARGS -options_file ${FS}/slump.opts -slump_n 10 -progress_interval 0)
# ... on a free-slip floor (-slump_slip): no floor friction holds the base, so the block slumps further than
# the no-slip run's upper bound above and slides to the floor's ends (reported, floor_end_reached); the
# slip walls' normal term keeps every particle in the tank (status ok; without it the 20-row run lost one
# through the floor). Measured 0.655, at rest at t = 0.51 s: bounds 0.55 (the no-slip bound) to 0.8.
hbsph_run_test(run_slump_slip_n10 2 CHECKS --equal at_rest=true --equal floor_slip=true --equal floor_end_reached=true --equal status=\"ok\"
  --max t_rest=1 --min slump_ratio=0.55 --max slump_ratio=0.8 ARGS -options_file ${FS}/slump.opts -slump_n 10 -slump_slip -progress_interval 0)
# The preflight's particle count of a tank scene (HbsphTankParticleEstimate: its walls' lattice points
# counted, its block's fluid from the block's volume) against the particles the run makes. Without it the box's
# volume over dx^3 gave 10 times the count of a 3D slump and refused a 1e5-particle run on a 24 GB node
# (slump_n 50: 3.5e6 particles, 48 GB). Measured: 16,261 estimated against 16,248 made (3D cylinder, 12 rows;
# 45,091 against 45,128 at 20 rows), the difference the lattice's rounding at the cylinder's surface: bounds
# 0.97 .. 1.03; the 2D block is exact (578 against 578).
hbsph_run_test(particle_estimate_slump3d 2 CHECKS --ratio particle_estimate/n_total=0.97:1.03 --equal status=\"ok\"
  ARGS -options_file ${FS}/slump.opts -dim 3 -slump_n 12 -max_steps 1 -progress_interval 0)
hbsph_run_test(particle_estimate_dambreak 2 CHECKS --ratio particle_estimate/n_total=0.999:1.001 --equal status=\"ok\"
  ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -max_steps 1 -progress_interval 0)

# Bad input of the free-surface scenes: refused before any work, the option named, nothing written.
hbsph_run_test(bad_gravity 2 CHECKS "--fail=-gravity 0: allowed > 0 \\(scene dambreak is driven by gravity\\)" ARGS -options_file ${FS}/dambreak.opts -gravity 0)
hbsph_run_test(bad_gravity_unused 2 CHECKS "--fail=-gravity 9.81: not used by this run" ARGS ${BENCH} -gravity 9.81)
hbsph_run_test(bad_ke_stop_high 2 CHECKS "--fail=-ke_stop 1.5: allowed \\(0, 1\\)" ARGS -options_file ${FS}/slump.opts -ke_stop 1.5)
hbsph_run_test(bad_ke_stop_zero 2 CHECKS "--fail=-ke_stop 0: allowed \\(0, 1\\)" ARGS -options_file ${FS}/slump.opts -ke_stop 0)
# A restart with the other continuity under shifting is refused (the checkpoint's operators carry it).
hbsph_run_test(restart_dambreak_source 2 ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -max_steps 5 -checkpoint_interval 5 -progress_interval 0 FIXTURES_SETUP restart_db)
hbsph_run_test(bad_restart_shift_continuity 2 CHECKS "--fail=-wall_velocity zero -shift_continuity flow: this run has .* -shift_continuity transport"
  ARGS -options_file ${FS}/dambreak.opts -dambreak_n 10 -shift_continuity transport -restart ${HBSPH_RUN_OUT}/restart_dambreak_source/checkpoint_00000005.h5 FIXTURES_REQUIRED restart_db)
# A restart whose options disagree with the checkpoint's walls (free slip or not) is refused, both ways:
# the particles' kinds come from the checkpoint, the pair loops from the options.
hbsph_run_test(restart_slump_slip_source 2 ARGS -options_file ${FS}/slump.opts -slump_n 8 -slump_slip -max_steps 5 -checkpoint_interval 5 -progress_interval 0 FIXTURES_SETUP restart_slip)
hbsph_run_test(bad_restart_slip_dropped 2 CHECKS "--fail=its walls are free slip, but this run's options ask for no-slip walls"
  ARGS -options_file ${FS}/slump.opts -slump_n 8 -restart ${HBSPH_RUN_OUT}/restart_slump_slip_source/checkpoint_00000005.h5 FIXTURES_REQUIRED restart_slip)
hbsph_run_test(restart_slump_noslip_source 2 ARGS -options_file ${FS}/slump.opts -slump_n 8 -max_steps 5 -checkpoint_interval 5 -progress_interval 0 FIXTURES_SETUP restart_noslip)
hbsph_run_test(bad_restart_slip_added 2 CHECKS "--fail=its walls are no slip, but this run's options ask for free-slip walls"
  ARGS -options_file ${FS}/slump.opts -slump_n 8 -slump_slip -restart ${HBSPH_RUN_OUT}/restart_slump_noslip_source/checkpoint_00000005.h5 FIXTURES_REQUIRED restart_noslip)
hbsph_run_test(bad_shift_continuity 2 CHECKS "--fail=-shift_continuity sideways: allowed transport flow" ARGS -options_file ${FS}/dambreak.opts -shift_continuity sideways)
hbsph_run_test(bad_shift_continuity_unused 2 CHECKS "--fail=-shift_continuity flow: not used by this run" ARGS -options_file ${FS}/incline.opts -shift_continuity flow)
hbsph_run_test(bad_dambreak_a 2 CHECKS "--fail=-dambreak_a -0.1: allowed > 0" ARGS -options_file ${FS}/dambreak.opts -dambreak_a -0.1)
hbsph_run_test(bad_slump_height 2 CHECKS "--fail=-slump_height -1: allowed > 0" ARGS -options_file ${FS}/slump.opts -slump_height -1)
hbsph_run_test(bad_incline_depth 2 CHECKS "--fail=-incline_depth -0.25: allowed > 0" ARGS -options_file ${FS}/incline.opts -incline_depth -0.25)
hbsph_run_test(bad_incline_angle 2 CHECKS "--fail=-incline_angle 90: allowed \\(0, 90\\) degrees" ARGS -options_file ${FS}/incline.opts -incline_angle 90)
hbsph_run_test(bad_tank_depth 2 CHECKS "--fail=-tank_depth 0: allowed > 0" ARGS -options_file ${FS}/tank.opts -tank_depth 0)
# a block outside its tank or overlapping a wall
hbsph_run_test(bad_dambreak_outside 2 CHECKS "--fail=-dambreak_length 0.05: the column .* does not fit in the tank .*allowed >= a" ARGS -options_file ${FS}/dambreak.opts -dambreak_length 0.05)
hbsph_run_test(bad_slump_floor 2 CHECKS "--fail=-slump_floor 0.05: allowed > -slump_width 0.1" ARGS -options_file ${FS}/slump.opts -slump_floor 0.05)
