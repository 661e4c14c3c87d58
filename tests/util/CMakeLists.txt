# util/: the standalone SVG plots of the reports (well-formedness, markers, ticks, escaping).
demcal_add_test(test_util_svg LABEL unit SOURCES test_svg.cpp LIBS demcal_util)
