"""`keeper`: hold the point `distance` metres out from the goal's centre towards the ball."""
from opponents.registry import opponent
from opponents.steering import drive_to, unit


@opponent("keeper", "stand between the ball and the centre of the goal, on an arc `distance` m out",
          distance=(1.5, (0.2, 5.0)))
def keeper(scene, k, distance):
    post = scene.goal + distance * unit(scene.ball - scene.goal)
    roll, steer = drive_to(scene, k, post, arrive=0.25, face=scene.ball)
    return roll, steer, 0.0 * roll
