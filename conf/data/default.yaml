# Subjects whose recordings live in raw/<subject>/ (one stage instance each).
subjects: [virtual_01]
