#include "test_pipeline.cpp"
TEST(Debug, NeesVsNoise) {
  for (double s : {0.3, 1.0, 3.0}) {
    for (bool blind : {false, true}) {
    Runner run;
    run.step_p *= s;
    run.step_theta *= s;
    run.blind = blind;
    run.run(90);
    const auto& st = run.plugin.statistics();
    printf("scale %.2f blind %d: nees %.2f rmsP %.4f rmsA %.5f acc %ld chi2rej %ld trifail %ld updates %d\n", s, blind, run.meanNees(),
           run.rmsPosition(), run.rmsAngle(), st.accepted, st.chi2_rejected, st.triangulation_failed, run.k.updates);
    }
  }
}
