# TransceiverPlant FMU (FMI 2.0 and 3.0) over the transceiver library; the system description is built in.
pysim_add_fmu(NAME TransceiverPlant SOURCES model.cpp LIBS pysim_transceiver)
