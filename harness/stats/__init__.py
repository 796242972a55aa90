"""Pure statistics, beside the trajectory maths and importing only numpy, scipy and itself: the paired and
independent tests with their effect sizes, bootstrap intervals and Holm (:mod:`.pairtest`), and the summaries and
comparisons of arms built on them (:mod:`.arms`)."""
