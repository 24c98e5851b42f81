# The wire protocol between launcher, renderers and compositors lives here (one definition of every
# message, its fields, sizes and version). The distributed pipeline adds it; nothing is built yet.
