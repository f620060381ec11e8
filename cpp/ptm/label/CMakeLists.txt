# label: distance table, polyhedra search, labeling element model (Kurihara et al. 2002, sec. 3).
ptm_add_library(label
  SRCS body_model.cc distance_table.cc rigid_fit.cc part_search.cc compile_body.cc body_search.cc body_evidence.cc body_ambiguity.cc body_reference.cc labeler.cc labeler_temporal.cc labeler_fill.cc adapt.cc
       pose_prior.cc thread_pool.cc scenes.cc scene.cc
  DEPS Eigen3::Eigen Threads::Threads)
# sqrt without errno lets the distance table loop vectorise; no other fast-math flag.
target_compile_options(ptm_label PRIVATE -fno-math-errno)

ptm_add_test(label_test
  SRCS body_model_test.cc body_search_test.cc distance_table_test.cc rigid_fit_test.cc part_search_test.cc
       labeler_basic_test.cc labeler_batch_test.cc labeler_body_test.cc labeler_continuity_test.cc
       labeler_lone_test.cc labeler_options_test.cc labeler_partial_test.cc labeler_prior_test.cc
       labeler_reference_test.cc labeler_threads_test.cc labeler_widen_test.cc labeler_test_util.cc
       thread_pool_test.cc budget_test.cc adapt_test.cc pose_prior_test.cc compile_body_test.cc
       scene_test.cc
  DEPS ptm_label)

ptm_add_benchmark(label_benchmark SRCS label_benchmark.cc DEPS ptm_label)
