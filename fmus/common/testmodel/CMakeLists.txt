pysim_add_fmu(NAME GlueTestOscillator SOURCES model.cpp NO_INSTALL)
