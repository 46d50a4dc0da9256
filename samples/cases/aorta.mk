# Real contrast-enhanced MR angiogram of an abdominal aorta (VMTK test data). It is not shipped
# with endoproto: it is read from the shared data folder beside the checkout.
CASE_KIND := scan
INPUT := $(SHARED_DATA)/vmtk-aorta/aorta.mha
