# Rerun: off
mode: "off"
rollouts: centers   # none | centers (each iteration's center and the final bests) | all
url: null           # connect: the viewer's gRPC url (null: rerun's default)
