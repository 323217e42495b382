# expect: reference_vehicle_refused.yaml:7:12: plant.vehicle: vehicle 'my_boat:VEHICLE' is a module:attribute reference: importing it runs the code of module 'my_boat'
name: reference_vehicle_refused
trajectory:
  pieces:
    - {type: line, start: [0.0, 0.0], velocity: [1.0, 0.0], duration: 10.0}
plant:
  vehicle: my_boat:VEHICLE
