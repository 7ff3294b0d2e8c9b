; Two robots, one in room1 and one in room2, swap rooms through door1: each holds the door
; while the other passes.
(define (problem doors-swap)
  (:domain doors)
  (:objects r1 r2 - robot room1 room2 - room door1 - door)
  (:init (at r1 room1) (at r2 room2) (free r1) (free r2)
         (door-at door1 room1) (door-at door1 room2)
         (connects door1 room1 room2) (connects door1 room2 room1))
  (:goal (and (at r1 room2) (at r2 room1))))
