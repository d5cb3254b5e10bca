# The study drivers (scripts/study.py, issue 6): unit tests of their parsing and fitting, and the smoke
# study (every study path once on tiny cases, about 2 minutes on 2 cores), its RESULTS.md written into the
# build tree (docs/RESULTS.md is left alone).
add_test(NAME study_unit COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study/test_study.py)
set_tests_properties(study_unit PROPERTIES LABELS study TIMEOUT 120)
add_test(NAME study_smoke COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/scripts/study.py --mode smoke
  --hbsph $<TARGET_FILE:hbsph> --out ${CMAKE_CURRENT_BINARY_DIR}/study-smoke
  --write-doc --doc ${CMAKE_CURRENT_BINARY_DIR}/study-smoke/doc/RESULTS.md)
set_tests_properties(study_smoke PROPERTIES
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_btl=self,vader,tcp;OMPI_MCA_btl_vader_single_copy_mechanism=none"
  TIMEOUT 900 LABELS study PROCESSORS 2)
# The particle model of scripts/lattice_reference.py (the reference of hbsph's operator options) against the
# row-collapsed lattice model and closed forms.
add_test(NAME lattice_model_unit COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study/test_lattice_model.py)
set_tests_properties(lattice_model_unit PROPERTIES LABELS study TIMEOUT 300)
